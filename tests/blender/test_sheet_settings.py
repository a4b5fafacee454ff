"""The Sheets / Thickness build settings: conversion to core parameters and the source hash (no bpy)."""

import numpy as np

from adf_addon.blender.settings import BuildSettings, source_hash


def test_default_leaves_the_hash_of_older_adfs_alone():
    canonical = BuildSettings().canonical()
    assert "sheets" not in canonical and "thickness" not in canonical
    assert BuildSettings().params().thickness is None  # automatic: one finest cell
    assert source_hash("g", BuildSettings()) == source_hash("g", BuildSettings(sheets=True, thickness=0.0))


def test_off_and_custom_thickness_are_hashed_and_passed_on():
    off, custom = BuildSettings(sheets=False), BuildSettings(thickness=0.02)
    assert off.canonical()["thickness"] == 0.0 and off.params().thickness == 0.0
    assert custom.params().thickness == float(np.float32(0.02))
    hashes = {source_hash("g", s) for s in (BuildSettings(), off, custom)}
    assert len(hashes) == 3
    # Off wins over a custom thickness (the field is greyed out in the panel).
    assert BuildSettings(sheets=False, thickness=0.02).params().thickness == 0.0
