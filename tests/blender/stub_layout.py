"""A stand-in for ``UILayout`` that records draw calls and checks the names they use."""

import bpy

#: ``dir(bpy.ops.<category>)`` once per category: it lists every operator (hundreds) and panels name several
#: per draw, thousands of times in the fuzz case. Registering the add-on never removes an operator mid-case.
_OPERATORS: dict = {}


def _has_operator(idname: str) -> bool:
    category, _, op = idname.partition(".")
    names = _OPERATORS.get(category)
    if names is None or op not in names:
        names = _OPERATORS[category] = set(dir(getattr(bpy.ops, category)))  # refreshed on a miss
    return op in names


class StubLayout:
    """Records a panel's draw calls and checks every prop and operator it names exists."""

    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        if name in ("row", "column", "box", "split", "column_flow", "grid_flow"):
            return lambda *a, **k: self._child(name)
        raise AttributeError(name)

    def _child(self, name):
        self.calls.append(name)
        return self

    def label(self, text="", **_kw):
        self.calls.append(("label", text))

    def separator(self, **_kw):
        pass

    def prop(self, owner, name, **_kw):
        assert name in owner.bl_rna.properties, f"{type(owner).__name__} has no property {name!r}"
        self.calls.append(("prop", name))

    def template_list(self, list_type, list_id, owner, name, active_owner, active_name, **_kw):
        assert list_type in dir(bpy.types), f"no UIList {list_type}"
        assert name in owner.bl_rna.properties and active_name in active_owner.bl_rna.properties
        self.calls.append(("template_list", list_type))

    def operator_menu_enum(self, idname, prop, **_kw):
        assert _has_operator(idname), f"no operator {idname}"
        self.calls.append(("operator_menu_enum", idname, prop))

    def operator(self, idname, **_kw):
        assert _has_operator(idname), f"no operator {idname}"
        self.calls.append(("operator", idname))
        return type("OperatorProps", (), {})()


class OwnLayout:
    """``self`` for a draw method that draws its own properties (preferences): a stub layout, real props."""

    def __init__(self, owner):
        self.layout = StubLayout()
        self._owner = owner

    def __getattr__(self, name):
        return getattr(self._owner, name)
