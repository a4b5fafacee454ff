"""The trade-off sweep's committed JSON: rounded numbers, one row per line (the sweep and the model check write it)."""

from __future__ import annotations

import json


def _rounded(obj, digits: int = 5):
    """``obj`` with every float rounded to ``digits`` significant digits (timings and errors need no more)."""
    if isinstance(obj, float):
        return float(f"{obj:.{digits}g}")
    if isinstance(obj, dict):
        return {k: _rounded(v, digits) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_rounded(v, digits) for v in obj]
    return obj


def dump(data: dict) -> str:
    """The JSON document with one row per line (diff-friendly, a third of the indented size)."""
    data = _rounded(data)
    parts = []
    for key, value in data.items():
        if isinstance(value, list) and value and isinstance(value[0], dict):
            body = "[\n" + ",\n".join(json.dumps(v, separators=(",", ":")) for v in value) + "\n]"
        elif key == "model" and isinstance(value, dict):
            body = "{\n" + ",\n".join(f"{json.dumps(k)}: {json.dumps(v, separators=(',', ':'))}"
                                       for k, v in value.items()) + "\n}"
        else:
            body = json.dumps(value)
        parts.append(f"{json.dumps(key)}: {body}")
    return "{\n" + ",\n".join(parts) + "\n}\n"
