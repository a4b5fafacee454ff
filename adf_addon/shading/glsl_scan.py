"""Checks that a GLSL *body* declares nothing the generated prelude owns.

Bodies under ``shaders/`` are shared verbatim by two hosts: moderngl, where
:mod:`.glsl_prelude` writes ``#version`` and every declaration, and Blender,
whose ``GPUShaderCreateInfo`` writes its own. A body that declared a uniform,
an input or a ``#version`` itself would compile in one host and break (or
silently shadow) in the other, so such text is rejected.

The scanner is lexical but scope-aware: storage qualifiers are only
declarations at global scope, so ``in``/``out``/``inout`` inside a function's
parameter list or body are fine.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: Keywords that, at global scope, can only start an interface declaration.
FORBIDDEN_QUALIFIERS = frozenset(
    {"uniform", "in", "out", "inout", "varying", "attribute", "buffer", "layout", "flat", "smooth",
     "noperspective", "centroid", "sample", "patch", "shared"}
)
#: Preprocessor directives only the prelude may issue.
FORBIDDEN_DIRECTIVES = frozenset({"version", "extension", "include"})

_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|[(){}]")
_DIRECTIVE = re.compile(r"^\s*#\s*([A-Za-z_]+)")
_MAIN = re.compile(r"\bvoid\s+main\s*\(\s*(void\s*)?\)")


@dataclass(frozen=True)
class Violation:
    """A forbidden declaration: 1-based ``line`` of ``source`` and the offending ``text``."""

    source: str
    line: int
    text: str

    def __str__(self) -> str:
        return f"{self.source}:{self.line}: {self.text}"


def strip_comments(text: str) -> str:
    """``text`` with ``//`` and ``/* */`` comments blanked, newlines kept (so line numbers stay)."""

    def blank(match: re.Match) -> str:
        return re.sub(r"[^\n]", " ", match.group(0))

    return re.sub(r"//[^\n]*|/\*.*?\*/", blank, text, flags=re.S)


def scan_body(text: str, source: str = "<body>") -> list[Violation]:
    """Every forbidden declaration in the GLSL body ``text`` (empty list: clean)."""
    violations = []
    brace = paren = 0
    for number, line in enumerate(strip_comments(text).splitlines(), start=1):
        directive = _DIRECTIVE.match(line)
        if directive:
            if directive.group(1) in FORBIDDEN_DIRECTIVES:
                violations.append(Violation(source, number, line.strip()))
            continue  # #define bodies may mention anything
        for token in _TOKEN.findall(line):
            if token == "{":
                brace += 1
            elif token == "}":
                brace = max(brace - 1, 0)
            elif token == "(":
                paren += 1
            elif token == ")":
                paren = max(paren - 1, 0)
            elif brace == 0 and paren == 0 and token in FORBIDDEN_QUALIFIERS:
                violations.append(Violation(source, number, line.strip()))
                break
    return violations


def defines_main(text: str) -> bool:
    """Does the body define ``void main()``?"""
    return bool(_MAIN.search(strip_comments(text)))
