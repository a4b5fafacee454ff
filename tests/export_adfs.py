"""ADFs the export tests share, built once per test session (plain cached functions, not fixtures,
so several test modules reuse them)."""

from functools import cache

from conftest import shared_mesh_path


@cache
def real_mesh(name: str):
    from adf_addon.core import Mesh

    return Mesh.from_file(shared_mesh_path(name))


@cache
def real_adf(name: str, level: int = 8, crack_free: bool = False):
    """A surface ADF of ``../shared/meshes/<name>`` with the default threshold."""
    from adf_addon.core import BuildParams, build

    return build(real_mesh(name), BuildParams(kind="surface", max_level=level, crack_free=crack_free))


@cache
def demo_adf(shape: str, level: int = 6, offset: float = 0.0):
    """A surface ADF of a generated shape, optionally translated by ``offset`` on every axis."""
    from adf_addon.cli.demo_shapes import demo_mesh
    from adf_addon.core import BuildParams, Mesh, build

    mesh = demo_mesh(shape)
    mesh = Mesh.from_arrays(mesh.vertices + offset, mesh.faces)
    return mesh, build(mesh, BuildParams(kind="surface", max_level=level))
