"""The command line: JSON stats, sampling, and one-line errors with a non-zero exit."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, shared_mesh_path

REQUIRED_BUILD_KEYS = {
    "kind",
    "max_level",
    "leaves",
    "samples",
    "bytes_total",
    "build_seconds",
    "max_error",
    "rms_error",
}


def run(*args, check=True):
    proc = subprocess.run(
        [sys.executable, "-m", "adf_addon", *map(str, args)], cwd=ROOT, capture_output=True, text=True
    )
    if check and proc.returncode != 0:
        raise AssertionError(proc.stderr)
    return proc


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "spot.npz"
    proc = run("build", shared_mesh_path("spot.obj"), "-o", out, "--max-level", 5, "--error-points", 5000, "--json")
    return out, json.loads(proc.stdout)


def test_build_json_has_required_keys(built):
    _, stats = built
    assert REQUIRED_BUILD_KEYS <= set(stats)
    assert stats["kind"] == "surface" and stats["max_level"] == 5
    assert stats["max_error"] > 0 and stats["rms_error"] <= stats["max_error"]


def test_stats_and_sample(built, tmp_path):
    path, stats = built
    again = json.loads(run("stats", path, "--json").stdout)
    assert again["leaves"] == stats["leaves"] and again["bytes_total"] == stats["bytes_total"]
    assert "stored bytes" in run("stats", path).stdout
    pts = np.random.default_rng(0).normal(size=(100, 3))
    np.save(tmp_path / "p.npy", pts)
    run("sample", path, tmp_path / "p.npy", "-o", tmp_path / "d.npy")
    from adf_addon.core import sample, storage

    assert np.array_equal(np.load(tmp_path / "d.npy"), sample(storage.load(path), pts))


def test_demo_shape_build(tmp_path):
    stats = json.loads(
        run("build", "demo:sphere", "-o", tmp_path / "s.npz", "--max-level", 4, "--error-points", 1000, "--json").stdout
    )
    assert stats["leaves"] > 0


def test_target_error_reports_the_model_plan_in_json(tmp_path):
    stats = json.loads(
        run("build", "demo:torus", "-o", tmp_path / "t.npz", "--kind", "boundary", "--target-error", "0.01",
            "--error-points", 20000, "--json").stdout
    )
    plan = stats["plan"]
    assert plan["model"] == "tradeoff_model" and plan["kind"] == stats["kind"] == "boundary"
    assert stats["max_level"] == plan["max_level"] and stats["threshold"] == plan["error"]
    assert plan["meets_target"] and stats["error"]["band"]["max"] <= 0.01
    assert {o["kind"] for o in plan["alternatives"]} == {"boundary", "surface"}
    text = run("stats", tmp_path / "t.npz").stdout
    assert "model picked" in text and "target error" in text


def test_crack_free_flag(tmp_path):
    stats = json.loads(
        run("build", "demo:torus", "-o", tmp_path / "c.npz", "--max-level", 6, "--crack-free",
            "--error-points", 1000, "--json").stdout
    )
    assert stats["params"]["crack_free"] is True and stats["crack_free"]["t_junctions"] > 0
    assert "crack-free" in run("stats", tmp_path / "c.npz").stdout


@pytest.mark.parametrize(
    "args",
    [
        ["build", "missing.obj", "-o", "x.npz"],
        ["build", "demo:sphere", "-o", "x.npz", "--max-level", "13"],
        ["build", "demo:sphere", "-o", "x.npz", "--error", "-1"],
        ["build", "demo:sphere", "-o", "x.npz", "--error", "nan"],
        ["build", "demo:sphere", "-o", "x.npz", "--error", "1", "--target-error", "1"],
        ["build", "demo:sphere", "-o", "x.npz", "--surface-tolerance", "2"],
        ["build", "demo:sphere", "-o", "x.npz", "--max-memory", "0"],
        ["build", "demo:sphere", "-o", "/nonexistent-dir/x.npz"],
        ["build", "demo:nothing", "-o", "x.npz"],
        ["build", "demo:sphere", "-o", "x.npz", "--kind", "weird"],
        ["build", "demo:sphere"],
        ["stats", "missing.npz"],
        ["sample", "missing.npz", "p.npy", "-o", "o.npy"],
        ["frobnicate"],
    ],
)
def test_bad_arguments_give_one_line_errors(args, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "adf_addon", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr


def test_bad_points_file(built, tmp_path):
    path, _ = built
    np.save(tmp_path / "bad.npy", np.zeros((4, 2)))
    proc = run("sample", path, tmp_path / "bad.npy", "-o", tmp_path / "o.npy", check=False)
    assert proc.returncode == 2 and "(N, 3)" in proc.stderr
