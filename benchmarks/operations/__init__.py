"""Bakes of field operations against the same formula on exact distances (python -m benchmarks.operations)."""
