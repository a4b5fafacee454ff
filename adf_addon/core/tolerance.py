"""The one place where the core's numerical tolerances and defaults live.

Like trimesh's ``tol`` object: code that needs a tolerance reads it from
:data:`tol` instead of writing a literal, so a reader can find every numerical
assumption here and tests can reason about them.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerance:
    #: Padding of the cubic domain around the mesh bounds, as a fraction of the
    #: largest extent on each side. Keeps the surface away from the box faces so
    #: rays entering the box start outside the surface.
    domain_padding: float = 0.05
    #: Smallest domain size relative to the mesh's coordinate magnitude: a
    #: point-like mesh still gets a cube whose finest cells float64 positions
    #: can resolve (2^-12 of it is still 4000x the float64 spacing). Positions
    #: are never float32: the GPU works relative to the ADF origin.
    min_domain_relative: float = 1e-12
    #: Absolute floor of the domain size (for a mesh at the origin that is a
    #: single point).
    min_domain_absolute: float = 1e-9
    #: Triangles whose doubled area is below this fraction of the squared
    #: domain size are degenerate (zero area) and are dropped by the repair.
    degenerate_area_relative: float = 1e-14
    #: An enclosed signed volume below -this x extent^3 marks an inside-out mesh.
    inverted_volume_relative: float = 1e-3
    #: Generalized winding number above which a point is inside.
    winding_inside: float = 0.5
    #: Barnes-Hut accuracy of the fast first pass of the winding number
    #: (libigl's default, 2.0, is the reference). Measured on the four shared
    #: scans at 0.9-1.5M build and random points: 2.0-2.6x faster than the
    #: reference, largest deviation from it 0.049 (teapot); 0.061 on a
    #: 64-sided cylinder, whose long sliver triangles are the worst case seen.
    winding_fast_accuracy: float = 1.25
    #: Points whose first-pass winding number is within this of
    #: ``winding_inside`` get the exact one (the nearest integer less the hole
    #: caps' exact winding number, core/distance.py): 6.6x the largest
    #: deviation measured, and about 4% of a bunny build's points.
    winding_recheck_margin: float = 0.4
    #: Accuracy of the reference winding number (libigl's default).
    winding_reference_accuracy: float = 2.0
    #: Allowance for libigl's Barnes-Hut error in a computed winding number
    #: when a sign is inherited (``core/winding_bound.py``): a sample's certified
    #: margin is |w - 0.5| less this, and a neighbour inherits its sign only if
    #: that margin, less the bound on w's change, still exceeds it (so the
    #: reference accuracy would give the same sign there). 1.6x the largest
    #: deviation of the fast pass from the reference measured (0.061).
    winding_error_allowance: float = 0.1
    #: Default fraction of the smallest |sample| a surface ADF tolerates as
    #: reconstruction error outside surface cells (the seed's 10%).
    surface_tolerance: float = 0.1
    #: Deepest octree level the core accepts. 12 levels give 4097^3 lattice
    #: keys (< 2^63) and 8^12 Morton codes (< 2^63); deeper would overflow the
    #: int64 keys and no memory budget on a 24 GiB machine could hold it.
    max_level_ceiling: int = 12
    #: A cell splits when its 19-point error estimate exceeds this fraction of
    #: the threshold: the worst ratio of a leaf's true max error (20,000 fresh
    #: points) to its estimate measured on a sphere and a torus at levels 5-7
    #: was 2.45 (kinks of the medial axis between test points); see
    #: core/threshold.py and benchmarks/threshold.
    error_test_margin: float = 0.4
    #: A cell one level above the max level whose 19-point estimate lies between that margin and the
    #: threshold is checked at its 8 octant centres too (the children's centres), and splits only when
    #: the larger estimate exceeds this fraction of the threshold (None: every such cell splits, as
    #: before issue 15's memory work). Calibrated by benchmarks/threshold (sphere, torus and bunny; global
    #: ADFs at levels 5-7, boundary and surface at 7; 20,000 fresh points per row): the worst max error /
    #: E in promised leaves was 0.901 at 0.6, 0.917 at 0.7 and 1.087 at 0.8 (torus, surface). Taken two
    #: levels above the max, a bunny level-5 leaf measured 1.11 E at 0.6 (27-point estimate 0.58 E, true
    #: max 1.26 E): coarser cells hold detail 27 points miss, so the look stays one level up. It cuts the
    #: level-8 surface bunny from 594,931 to 413,358 leaves (Spot -22%, Suzanne -9%).
    error_dense_margin: float | None = 0.7
    #: A max-level leaf is reported as missing the threshold when its error
    #: predicted from its parent and grandparent (core/threshold.py) exceeds
    #: this fraction of it. Calibrated with benchmarks/threshold on the sphere,
    #: the torus and the bunny at levels 5-7: at 1/6 two bunny rows still
    #: measured 1.07 and 1.03 x the threshold in promised leaves (scan detail
    #: below a cell does not decay like a smooth field); at 1/8 none is above 0.9.
    max_level_test_margin: float = 1.0 / 8.0
    #: Default shell thickness of sheets (zero-thickness and sub-cell-thin
    #: parts), in finest cells. Sheet leaves (core/sheets.py) hold a shell of
    #: any thickness between lattice planes, so this is chosen by the picture:
    #: thin enough that a sheet seen 3° above its plane is not fattened
    #: (IoU there: 0.05 cell 0.987, 0.1 0.984, 0.2 0.972, 1.0 0.899; every
    #: other picture of docs/benchmarks/sheets.md within 0.0006 of 0.1's).
    #: The tracer solves the shell's roots exactly, so a thin one is never
    #: missed; exports mesh it at least one voxel thick.
    sheet_thickness_cells: float = 0.05
    #: Default number of fresh random points used to measure the error.
    error_points: int = 100_000


tol = Tolerance()
