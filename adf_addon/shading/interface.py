"""Shader program interfaces: one JSON description per program, validated.

A program ``shaders/<name>.program.json`` is the single source of truth for
everything a GLSL body may use but must not declare (see :mod:`.glsl_scan`)::

    {
      "description": "...",
      "includes": ["lib/adf_query.interface.json"],   # library interfaces to merge
      "vertex": ["trace.vert.glsl"],                    # bodies, concatenated in order
      "fragment": ["lib/trilinear.glsl", "lib/adf_query.glsl", "trace.frag.glsl"],
      "defines": {"NAME": "value"},
      "uniforms": [{"name": "u_to_clip", "type": "mat4"}],          # push constants, <= 128 bytes
      "uniform_blocks": [{"type": "TraceParams", "name": "params",  # UBOs, std140
                          "members": [{"name": "iso", "type": "float"}, ...]}],
      "samplers": [{"name": "points", "type": "FLOAT_2D"}],
      "vertex_inputs": [{"name": "pos", "type": "vec3"}],
      "varyings": [{"name": "v_pos", "type": "vec3", "interpolation": "smooth"}],
      "fragment_outputs": [{"name": "frag_color", "type": "vec4"}],
      "depth_write": "any"
    }

A library interface (``lib/*.interface.json``) holds ``samplers``,
``uniforms`` (and optionally ``uniform_blocks``) and ``defines``; including it
merges them *before* the program's own, so library samplers take the first
slots. Slots and locations are assigned in list order and are the same in the
moderngl prelude and in the Blender create-info recipe.

Paths are resolved against a *search path* (default: the repository's
``shaders/``); an earlier directory overrides a later one, which lets a test
or a developer substitute a stand-in library.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..resources import shaders_dir
from . import glsl_types as gt
from .errors import ShaderInterfaceError
from .glsl_scan import defines_main, scan_body

#: The repository's shader directory.
# Installed (shaders/ inside the package) or from a checkout (beside it): one owner decides.
SHADER_DIR = shaders_dir()

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_GLSL_RESERVED = frozenset(
    "attribute const uniform varying buffer shared layout centroid flat smooth noperspective patch sample break "
    "continue do for while switch case default if else in out inout float int void bool true false discard return "
    "mat2 mat3 mat4 vec2 vec3 vec4 ivec2 ivec3 ivec4 uvec2 uvec3 uvec4 bvec2 bvec3 bvec4 uint struct precision "
    "main input output texture".split()
)
_PROGRAM_KEYS = {
    "description", "includes", "vertex", "fragment", "defines", "uniforms", "uniform_blocks", "samplers",
    "vertex_inputs", "varyings", "fragment_outputs", "depth_write",
}
_LIBRARY_KEYS = {"samplers", "uniforms", "uniform_blocks", "defines"}


@dataclass(frozen=True)
class Uniform:
    """A plain uniform (Blender: push constant) or a uniform-block member (``count`` > 1: an array of
    ``vec4``/``ivec4``/``mat4``, whose std140 stride is the type's size, so it packs without padding)."""

    name: str
    type: gt.ValueType
    count: int = 1

    @property
    def size(self) -> int:
        return self.type.size * self.count

    @property
    def glsl_declarator(self) -> str:
        return f"{self.name}[{self.count}]" if self.count > 1 else self.name


@dataclass(frozen=True)
class UniformBlock:
    """A std140 uniform block: GLSL struct ``type_name`` bound as ``name`` at ``slot``."""

    type_name: str
    name: str
    members: tuple[Uniform, ...]
    slot: int

    def _layout(self) -> tuple[list[int], int]:
        # An array is its elements in a row (vec4-strided types only, so std140 adds nothing between them).
        types = [t for m in self.members for t in [m.type] * m.count]
        offsets, size = gt.std_layout(types, "std140")
        starts = np.cumsum([0] + [m.count for m in self.members])[:-1]
        return [offsets[i] for i in starts], size

    @property
    def offsets(self) -> list[int]:
        """std140 byte offset of each member."""
        return self._layout()[0]

    @property
    def size(self) -> int:
        """Bytes of the block (a multiple of 16 once validated)."""
        return self._layout()[1]

    def typedef_source(self) -> str:
        """The GLSL ``struct`` both hosts declare the block with."""
        body = "".join(f"  {m.type.glsl} {m.glsl_declarator};\n" for m in self.members)
        return f"struct {self.type_name} {{\n{body}}};\n"


@dataclass(frozen=True)
class Sampler:
    """A texture sampler at texture unit ``slot``; ``type`` is Blender's enum (``FLOAT_3D``)."""

    name: str
    type: str
    slot: int

    @property
    def glsl(self) -> str:
        return gt.SAMPLER_TYPES[self.type]


@dataclass(frozen=True)
class Attribute:
    """A vertex input or fragment output at ``location``."""

    name: str
    type: gt.ValueType
    location: int


@dataclass(frozen=True)
class Varying:
    """A vertex → fragment value with an interpolation qualifier (``smooth`` | ``flat`` | ``noperspective``)."""

    name: str
    type: gt.ValueType
    interpolation: str


@dataclass(frozen=True)
class ProgramInterface:
    """A validated program description; source paths are absolute."""

    name: str
    path: Path
    vertex_sources: tuple[Path, ...]
    fragment_sources: tuple[Path, ...]
    defines: dict = field(default_factory=dict)
    uniforms: tuple[Uniform, ...] = ()
    blocks: tuple[UniformBlock, ...] = ()
    samplers: tuple[Sampler, ...] = ()
    vertex_inputs: tuple[Attribute, ...] = ()
    varyings: tuple[Varying, ...] = ()
    fragment_outputs: tuple[Attribute, ...] = ()
    depth_write: str = "unchanged"
    includes: tuple[Path, ...] = ()
    description: str = ""
    #: Fragment bodies made by the host, not read from a file (``(name, text)``; a stack's query library for any
    #: operand and its steps, :mod:`.stack_program`): they go in before the last fragment body, which holds main().
    generated_fragment: tuple[tuple[str, str], ...] = ()

    @property
    def push_constant_bytes(self) -> int:
        """Bytes the plain uniforms take as push constants (std430, as Blender's Vulkan backend counts)."""
        return gt.std_layout([u.type for u in self.uniforms], "std430")[1]

    def sources(self, stage: str) -> list[tuple[Path, str]]:
        """``(path, text)`` of each body of ``stage`` (``vertex`` | ``fragment``), in order."""
        paths = self.vertex_sources if stage == "vertex" else self.fragment_sources
        out = [(p, p.read_text(encoding="utf-8")) for p in paths]
        if stage == "fragment" and self.generated_fragment:
            out[-1:-1] = [(Path(f"<{name}>"), text) for name, text in self.generated_fragment]
        return out

    def uniform(self, name: str) -> Uniform:
        for u in self.uniforms:
            if u.name == name:
                return u
        raise KeyError(name)

    def sampler(self, name: str) -> Sampler:
        for s in self.samplers:
            if s.name == name:
                return s
        raise KeyError(name)

    def block(self, type_or_name: str) -> UniformBlock:
        for b in self.blocks:
            if type_or_name in (b.name, b.type_name):
                return b
        raise KeyError(type_or_name)


# ------------------------------------------------------------------ loading
def default_search_path() -> list[Path]:
    """Directories searched for programs, bodies and includes.

    ``ADF_SHADER_PATH`` (os.pathsep-separated) is searched before the
    repository's ``shaders/``.
    """
    extra = [Path(p) for p in os.environ.get("ADF_SHADER_PATH", "").split(os.pathsep) if p]
    return [*extra, SHADER_DIR]


def resolve(relative: str, search_path, what: str, owner: str) -> Path:
    """First existing ``dir / relative`` over ``search_path``; raises ShaderInterfaceError if none."""
    if not isinstance(relative, str) or not relative or Path(relative).is_absolute() or ".." in Path(relative).parts:
        raise ShaderInterfaceError(
            f"{owner}: {what} must be a relative path inside the shader directory, got {relative!r}"
        )
    for directory in search_path:
        candidate = Path(directory) / relative
        if candidate.is_file():
            return candidate.resolve()
    dirs = ", ".join(str(d) for d in search_path)
    raise ShaderInterfaceError(f"{owner}: {what} {relative!r} not found (searched {dirs})")


def list_programs(search_path=None) -> list[str]:
    """Names of every ``*.program.json`` on the search path (sorted, deduplicated)."""
    names = set()
    for directory in search_path or default_search_path():
        names.update(p.name[: -len(".program.json")] for p in Path(directory).glob("*.program.json"))
    return sorted(names)


def load_program(name: str, search_path=None) -> ProgramInterface:
    """Load and validate ``<name>.program.json`` (or a path to one).

    Raises:
        ShaderInterfaceError: with a one-line message naming the file and the problem.
    """
    search_path = [Path(p) for p in (search_path or default_search_path())]
    if name.endswith(".json") and Path(name).is_file():
        path = Path(name).resolve()
        search_path = [path.parent, *search_path]
    else:
        path = resolve(f"{name}.program.json", search_path, "program", name)
    program_name = path.name.split(".")[0]
    doc = _read_json(path)
    owner = str(path.name)
    _check_keys(doc, _PROGRAM_KEYS, owner)
    for required in ("vertex", "fragment", "fragment_outputs"):
        if required not in doc:
            raise ShaderInterfaceError(f"{owner}: missing required key {required!r}")

    includes = [resolve(inc, search_path, "include", owner) for inc in _list(doc, "includes", owner)]
    samplers_raw, uniforms_raw, blocks_raw, defines = [], [], [], {}
    for inc in includes:
        lib = _read_json(inc)
        lib_owner = inc.name
        if not isinstance(lib, dict):
            raise ShaderInterfaceError(f"{lib_owner}: a library interface must be a JSON object")
        # Unknown keys in a library interface (documentation, function lists) are
        # ignored: the library is owned elsewhere and may describe more than we need.
        samplers_raw += [(s, lib_owner) for s in _list(lib, "samplers", lib_owner)]
        uniforms_raw += [(u, lib_owner) for u in _list(lib, "uniforms", lib_owner)]
        blocks_raw += [(b, lib_owner) for b in _list(lib, "uniform_blocks", lib_owner)]
        _merge_defines(defines, lib.get("defines", {}), lib_owner)
    samplers_raw += [(s, owner) for s in _list(doc, "samplers", owner)]
    uniforms_raw += [(u, owner) for u in _list(doc, "uniforms", owner)]
    blocks_raw += [(b, owner) for b in _list(doc, "uniform_blocks", owner)]
    _merge_defines(defines, doc.get("defines", {}), owner)

    iface = ProgramInterface(
        name=program_name,
        path=path,
        vertex_sources=tuple(resolve(s, search_path, "vertex source", owner) for s in _sources(doc, "vertex", owner)),
        fragment_sources=tuple(
            resolve(s, search_path, "fragment source", owner) for s in _sources(doc, "fragment", owner)
        ),
        defines=defines,
        uniforms=tuple(_dedupe(_uniform(u, o) for u, o in uniforms_raw)),
        blocks=tuple(_block(b, o, slot) for slot, (b, o) in enumerate(blocks_raw)),
        samplers=tuple(
            Sampler(s.name, s.type, slot) for slot, s in enumerate(_dedupe(_sampler(s, o) for s, o in samplers_raw))
        ),
        vertex_inputs=tuple(
            _attribute(a, owner, i, "vertex input") for i, a in enumerate(_list(doc, "vertex_inputs", owner))
        ),
        varyings=tuple(_varying(v, owner) for v in _list(doc, "varyings", owner)),
        fragment_outputs=tuple(
            _attribute(a, owner, i, "fragment output") for i, a in enumerate(_list(doc, "fragment_outputs", owner))
        ),
        depth_write=_depth_write(doc.get("depth_write", "unchanged"), owner),
        includes=tuple(includes),
        description=str(doc.get("description", "")),
    )
    validate(iface)
    return iface


def validate(iface: ProgramInterface) -> None:
    """Cross-checks: unique names, budgets, layouts, and clean bodies with one ``main`` per stage."""
    owner = iface.path.name
    names: dict[str, str] = {}

    def claim(name: str, what: str) -> None:
        if name in names:
            raise ShaderInterfaceError(f"{owner}: {what} {name!r} clashes with the {names[name]} of the same name")
        names[name] = what

    for u in iface.uniforms:
        claim(u.name, "uniform")
    for s in iface.samplers:
        claim(s.name, "sampler")
    for b in iface.blocks:
        claim(b.name, "uniform block")
        claim(b.type_name, "uniform block type")
    for a in iface.vertex_inputs:
        claim(a.name, "vertex input")
    for v in iface.varyings:
        claim(v.name, "varying")
    for a in iface.fragment_outputs:
        claim(a.name, "fragment output")
    if not iface.fragment_outputs:
        raise ShaderInterfaceError(f"{owner}: a program needs at least one fragment output")
    if iface.push_constant_bytes > gt.PUSH_CONSTANT_LIMIT:
        raise ShaderInterfaceError(
            f"{owner}: plain uniforms need {iface.push_constant_bytes} bytes of push constants, more than the "
            f"{gt.PUSH_CONSTANT_LIMIT} Blender accepts without warning: move some into a uniform block"
        )
    for stage in ("vertex", "fragment"):
        mains = 0
        for path, text in iface.sources(stage):
            violations = scan_body(text, path.name)
            if violations:
                raise ShaderInterfaceError(
                    f"{owner}: body {violations[0]} declares what the interface owns "
                    f"(remove it and list it in the program JSON)"
                )
            mains += defines_main(text)
        if mains != 1:
            raise ShaderInterfaceError(f"{owner}: the {stage} stage defines main() {mains} times (expected once)")


# ------------------------------------------------------------------ parsing helpers
def _read_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ShaderInterfaceError(f"cannot read {path}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ShaderInterfaceError(f"{path.name} is not valid JSON: {exc}") from None


def _check_keys(doc, allowed: set, owner: str) -> None:
    if not isinstance(doc, dict):
        raise ShaderInterfaceError(f"{owner}: must be a JSON object")
    unknown = set(doc) - allowed
    if unknown:
        raise ShaderInterfaceError(f"{owner}: unknown keys {sorted(unknown)} (allowed: {sorted(allowed)})")


def _list(doc: dict, key: str, owner: str) -> list:
    value = doc.get(key, [])
    if not isinstance(value, list):
        raise ShaderInterfaceError(f"{owner}: {key!r} must be a list")
    return value


def _sources(doc: dict, key: str, owner: str) -> list[str]:
    value = _list(doc, key, owner)
    if not value:
        raise ShaderInterfaceError(f"{owner}: {key!r} must list at least one GLSL body")
    return value


def _ident(name, owner: str, what: str) -> str:
    if not isinstance(name, str) or not _IDENT.match(name):
        raise ShaderInterfaceError(f"{owner}: {what} name {name!r} is not a GLSL identifier")
    if name.startswith("gl_") or "__" in name or name in _GLSL_RESERVED:
        raise ShaderInterfaceError(f"{owner}: {what} name {name!r} is reserved in GLSL")
    return name


def _entry(entry, owner: str, what: str, keys: set) -> dict:
    if not isinstance(entry, dict) or "name" not in entry or "type" not in entry:
        raise ShaderInterfaceError(f"{owner}: each {what} must be an object with 'name' and 'type', got {entry!r}")
    unknown = set(entry) - keys
    if unknown:
        raise ShaderInterfaceError(f"{owner}: {what} {entry.get('name')!r} has unknown keys {sorted(unknown)}")
    _ident(entry["name"], owner, what)
    return entry


def _value_type(type_name, owner: str, what: str, allowed) -> gt.ValueType:
    if type_name not in allowed:
        raise ShaderInterfaceError(
            f"{owner}: {what} type {type_name!r} not supported (use one of {', '.join(allowed)})"
        )
    return gt.VALUE_TYPES[type_name]


def _uniform(entry, owner: str) -> Uniform:
    e = _entry(entry, owner, "uniform", {"name", "type", "doc"})
    return Uniform(e["name"], _value_type(e["type"], owner, f"uniform {e['name']!r}", tuple(gt.VALUE_TYPES)))


def _sampler(entry, owner: str) -> Sampler:
    e = _entry(entry, owner, "sampler", {"name", "type", "doc"})
    if e["type"] not in gt.SAMPLER_TYPES:
        raise ShaderInterfaceError(
            f"{owner}: sampler {e['name']!r} type {e['type']!r} not supported "
            f"(use one of {', '.join(gt.SAMPLER_TYPES)})"
        )
    return Sampler(e["name"], e["type"], -1)


def _dedupe(items) -> list:
    """Drop exact repeats (two includes declaring the same resource); conflicting repeats fail in validate()."""
    seen, out = set(), []
    for item in items:
        if item not in seen:
            seen.add(item)
            out.append(item)
    return out


def _block(entry, owner: str, slot: int) -> UniformBlock:
    if not isinstance(entry, dict) or {"type", "name", "members"} - set(entry):
        raise ShaderInterfaceError(f"{owner}: each uniform block needs 'type', 'name' and 'members', got {entry!r}")
    unknown = set(entry) - {"type", "name", "members", "doc"}
    if unknown:
        raise ShaderInterfaceError(f"{owner}: uniform block {entry['name']!r} has unknown keys {sorted(unknown)}")
    type_name = _ident(entry["type"], owner, "uniform block type")
    name = _ident(entry["name"], owner, "uniform block")
    allowed = tuple(t for t in gt.VALUE_TYPES if t not in ("vec3", "ivec3", "uvec3", "mat3"))
    members = []
    for m in entry["members"] if isinstance(entry["members"], list) else []:
        e = _entry(m, owner, f"member of {type_name}", {"name", "type", "doc", "count"})
        # vec3/mat3 pad differently in std140 than a C struct: Blender forbids them in UBOs.
        vtype = _value_type(e["type"], owner, f"{type_name}.{e['name']}", allowed)
        count = e.get("count", 1)
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ShaderInterfaceError(f"{owner}: {type_name}.{e['name']} count must be a positive integer")
        if count > 1 and vtype.glsl not in ("vec4", "ivec4", "uvec4", "mat4"):
            raise ShaderInterfaceError(f"{owner}: {type_name}.{e['name']}: arrays must be of vec4, ivec4, uvec4 "
                                       f"or mat4 (std140 pads other elements to 16 bytes)")
        members.append(Uniform(e["name"], vtype, count))
    if not members:
        raise ShaderInterfaceError(f"{owner}: uniform block {type_name} has no members")
    if len({m.name for m in members}) != len(members):
        raise ShaderInterfaceError(f"{owner}: uniform block {type_name} repeats a member name")
    block = UniformBlock(type_name, name, tuple(members), slot)
    packed = 0
    for member, offset in zip(block.members, block.offsets, strict=True):
        if offset != packed:
            raise ShaderInterfaceError(
                f"{owner}: {type_name}.{member.name} would get {offset - packed} bytes of implicit std140 padding: "
                f"reorder members or add explicit padding so vec4/mat4 members start on 16-byte boundaries"
            )
        packed += member.size
    if block.size % 16:
        raise ShaderInterfaceError(
            f"{owner}: uniform block {type_name} is {block.size} bytes; pad it to a multiple of 16 "
            f"(add {(16 - block.size % 16) // 4} float/int padding members)"
        )
    return block


def _attribute(entry, owner: str, location: int, what: str) -> Attribute:
    e = _entry(entry, owner, what, {"name", "type", "doc"})
    return Attribute(e["name"], _value_type(e["type"], owner, f"{what} {e['name']!r}", gt.ATTRIBUTE_TYPES), location)


def _varying(entry, owner: str) -> Varying:
    e = _entry(entry, owner, "varying", {"name", "type", "interpolation", "doc"})
    vtype = _value_type(e["type"], owner, f"varying {e['name']!r}", gt.ATTRIBUTE_TYPES)
    interp = e.get("interpolation", "smooth")
    if interp not in gt.INTERPOLATIONS:
        raise ShaderInterfaceError(
            f"{owner}: varying {e['name']!r} interpolation {interp!r} not one of {', '.join(gt.INTERPOLATIONS)}"
        )
    if vtype.is_integer and interp != "flat":
        raise ShaderInterfaceError(f"{owner}: integer varying {e['name']!r} must use 'flat' interpolation")
    return Varying(e["name"], vtype, interp)


def _depth_write(value, owner: str) -> str:
    if value not in gt.DEPTH_WRITES:
        raise ShaderInterfaceError(f"{owner}: depth_write {value!r} not one of {', '.join(gt.DEPTH_WRITES)}")
    return value


def _merge_defines(into: dict, defines, owner: str) -> None:
    if not isinstance(defines, dict):
        raise ShaderInterfaceError(f"{owner}: 'defines' must be an object of NAME: value")
    for name, value in defines.items():
        _ident(name, owner, "define")
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise ShaderInterfaceError(f"{owner}: define {name} must be a string or number, got {value!r}")
        if name in into and str(into[name]) != str(value):
            raise ShaderInterfaceError(f"{owner}: define {name} = {value!r} conflicts with {into[name]!r}")
        into[name] = str(value)


def with_defines(iface: ProgramInterface, defines: dict | None) -> ProgramInterface:
    """``iface`` with ``defines`` added or overriding its own: a compile-time variant of the same program."""
    if not defines:
        return iface
    for name, value in defines.items():
        _ident(name, iface.name, "define")
        if not isinstance(value, (str, int)) or isinstance(value, bool):
            raise ShaderInterfaceError(f"{iface.name}: define {name} must be a string or number, got {value!r}")
    import dataclasses

    return dataclasses.replace(iface, defines={**iface.defines, **{k: str(v) for k, v in defines.items()}})


def sheets_variant(uniforms: dict) -> dict:
    """The defines of the ADF query library for a pack with these uniforms: ``ADF_SHEETS`` 1 only where the
    ADF has sheet leaves (``adf_sheet_split >= 0``), so every other ADF runs code without any sheet path
    (on llvmpipe even a branch that is never taken costs about 20% of a frame: measured)."""
    return {"ADF_SHEETS": "1" if int(uniforms.get("adf_sheet_split", -1)) >= 0 else "0"}
