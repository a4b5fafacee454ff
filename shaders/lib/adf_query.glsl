// ADF point queries on the textures of adf_addon.gpu.pack (see docs/gpu-layout.md).
//
// GLSL 3.30 body: it declares nothing. The host declares, from
// adf_query.interface.json, the samplers adf_hash, adf_leaves, adf_normals,
// adf_brick_info, adf_coarse_info (sampler2D) and adf_grid, adf_bricks, adf_brick_normals
// (sampler3D) and the int uniforms adf_max_level, adf_hash_size,
// adf_hash_width, adf_hash_max_probes, adf_leaves_width, adf_grid_level,
// adf_normal_mode, adf_normals_width, adf_brick_level, adf_brick_shifts (three 5-bit shifts and
// bit 15: a 16-bit index grid), adf_coarse_count and ivec4 adf_coarse_ends_lo/_hi
// (that grid's coarse-leaf ends),
// adf_sheet_split, adf_sheet_table, adf_rim_base, plus float adf_size and adf_sheet_half; sampler2D
// adf_sheet_masks.
//
// Leaf handles: >= 0 is a leaf (hash/grid layouts) or a coarse leaf (brick
// layout) whose 8 corners are 2 texels of adf_leaves; < 0 is a leaf
// inside a brick of the brick layout (adf_brick_query), found by position.
//
// Points are ADF-local normalised coordinates u = (p - origin) / size, the
// domain being [0,1]^3. `level` is the resume level of the seed's Algorithm
// 4.1: start each ray at 1 and pass the same variable to all its queries.
// `probes` is incremented once per texel fetch of adf_hash or adf_grid.
// adf_addon/gpu/query_model.py is the numpy emulation
// of exactly this code: change both together.
//
// Compile-time paths (issue 15's frame time). A SIMD rasteriser runs both
// sides of a branch whenever its lanes disagree, and llvmpipe runs both sides
// of *every* branch, uniform ones included (measured: a grid pack's frames
// took 1.6x as long with the brick code present but never taken). So the
// host compiles only the paths its pack uses, from the pack's uniforms
// (adf_addon/shading/query_paths.py), through two defines declared in
// adf_query.interface.json (as ADF_SHEETS does for sheet leaves); their defaults keep every path, selected at run
// time by the uniforms as before. The uniform tests stay inside the #if
// blocks, so a program with more paths than its pack uses draws the same.
//   ADF_QUERY_PATHS:    1 index grid of the grid layout, 2 hash, 4 bricks with a 32-bit index grid,
//                       8 bricks with a 16-bit index grid
//   ADF_NORMAL_FORMATS: 1 rgb8, 2 float, 4 oct16 (adf_normal_mode 1, 2, 3)
#define ADF_HAS_GRID ((ADF_QUERY_PATHS & 1) != 0)
#define ADF_HAS_HASH ((ADF_QUERY_PATHS & 2) != 0)
#define ADF_HAS_GRID32 ((ADF_QUERY_PATHS & 4) != 0)
#define ADF_HAS_GRID16 ((ADF_QUERY_PATHS & 8) != 0)
#define ADF_HAS_BRICK ((ADF_QUERY_PATHS & 12) != 0)
#define ADF_HAS_TABLE ((ADF_QUERY_PATHS & 3) != 0)
#define ADF_HAS_NORMALS (ADF_NORMAL_FORMATS != 0)

const int ADF_ABSENT = -64;       // hash lookup result of a missing cell
const int ADF_KEY_BASE = 4096;    // coordinates and levels are packed base 2^12

ivec2 adf_texel(int index, int width)
{
    return ivec2(index % width, index / width);
}

// 32-bit spatial hash of cell (level, c): Teschner primes, then the
// MurmurHash3 finaliser. uint arithmetic wraps mod 2^32, like numpy uint32.
uint adf_cell_hash(int level, ivec3 c)
{
    uint h = (uint(c.x) * 73856093u) ^ (uint(c.y) * 19349663u) ^ (uint(c.z) * 83492791u)
           ^ (uint(level) * 2654435761u);
    h ^= h >> 16;
    h *= 0x85EBCA6Bu;
    h ^= h >> 13;
    h *= 0xC2B2AE35u;
    h ^= h >> 16;
    return h;
}

// Linear probing from the home slot. Returns the leaf index (>= 0), -next for
// an interior cell (next = level to descend to), or ADF_ABSENT. The home
// slot's A channel bounds the probe sequence of the keys homed there.
int adf_hash_lookup(int level, ivec3 c, inout int probes)
{
    int key_a = c.x + ADF_KEY_BASE * c.y;
    int key_b = c.z + ADF_KEY_BASE * level;
    int slot = int(adf_cell_hash(level, c) % uint(adf_hash_size));
    int bound = 1;
    for (int k = 0; k < bound; ++k) {
        vec4 e = texelFetch(adf_hash, adf_texel(slot, adf_hash_width), 0);
        probes += 1;
        if (k == 0) {
            bound = min(int(e.a), adf_hash_max_probes);
        }
        if (e.r < 0.0) {
            return ADF_ABSENT;  // empty slot: the probe sequence ends here
        }
        if (int(e.r) == key_a && int(e.g) == key_b) {
            return int(e.b);
        }
        slot = (slot + 1 == adf_hash_size) ? 0 : slot + 1;
    }
    return ADF_ABSENT;
}

// Finest-level cell of u: floor, then clamp to 2^L - 1 so u = 1 lands in the
// last cell, as core.sampling.locate does. u * 2^L is exact in float32.
ivec3 adf_fine_cell(vec3 u)
{
    int n = 1 << adf_max_level;
    return min(ivec3(floor(clamp(u, 0.0, 1.0) * float(n))), ivec3(n - 1));
}

// QUERY(level, u) of Algorithm 4.1: the leaf holding u. Walks from the resume
// level: a leaf ends the walk, an interior cell sends it down, an absent cell
// up; levels <= adf_grid_level are answered by the grid. On return `level`
// is the leaf's level (the next resume level). At most L + 2 levels are
// visited, so the loop bound never cuts a valid walk.
// The brick layout (adf_brick_level = G >= 0): one fetch of the level-G index
// grid; a coarse leaf ends there, a brick costs one header fetch (lo, range,
// mask, first cube), whose mask says whether the point's level-(G+1) child k
// is a leaf (its corners: the brick's first cube) or holds level-L leaves (the
// cube of that child). The handle names the brick, k and the corner in the cube.
// A 16-bit grid (bit 15 of adf_brick_shifts) holds v = texel * 65535: coarse
// leaves first, by level, then the bricks (from adf_coarse_count = end(G)).
// end(l), the number of coarse leaves of level <= l, is 16-bit slot l of
// adf_coarse_ends_lo/_hi (slots past G hold 65535), so a coarse leaf's level
// is the number of slots <= v: no loop, no indexing, the same work for every
// lane (a loop over the ends cost llvmpipe 5% of a frame).
int adf_coarse_level(int v)
{
    ivec4 a = adf_coarse_ends_lo, b = adf_coarse_ends_hi, w = ivec4(v);
    ivec4 n = ivec4(lessThanEqual(a & 0xFFFF, w)) + ivec4(lessThanEqual((a >> 16) & 0xFFFF, w))
            + ivec4(lessThanEqual(b & 0xFFFF, w)) + ivec4(lessThanEqual((b >> 16) & 0xFFFF, w));
    return n.x + n.y + n.z + n.w;
}

int adf_brick_query_info(vec3 u, inout int level, inout int probes, out vec4 info)
{
    info = vec4(0.0);
    ivec3 fine = adf_fine_cell(u);
    int depth = adf_max_level - adf_brick_level;
    ivec3 gc = fine >> depth;
    float e = texelFetch(adf_grid, gc, 0).r;
    probes += 1;
    int b = 0;
#if ADF_HAS_GRID16
    if ((adf_brick_shifts & 32768) != 0) {
        int v = int(e * 65535.0 + 0.5);
        if (v < adf_coarse_count) {
            level = adf_coarse_level(v);
            return v;
        }
        b = v - adf_coarse_count;
    }
#endif
#if ADF_HAS_GRID32
    if ((adf_brick_shifts & 32768) == 0) {
        if (e < 0.0) {
            int code = -1 - int(e);
            level = code & 15;
            return code >> 4;
        }
        b = int(e);
    }
#endif
    info = texelFetch(adf_brick_info, ivec2(b & ((1 << (adf_brick_shifts & 31)) - 1), b >> (adf_brick_shifts & 31)), 0);
    probes += 1;
    ivec3 sub = fine - (gc << depth);
    ivec3 o = sub >> max(depth - 1, 0);
    int k = o.x + 2 * o.y + 4 * o.z;
    bool leaf_child = ((int(info.b) >> k) & 1) != 0;
    level = leaf_child ? adf_brick_level + 1 : adf_max_level;
    ivec3 c = leaf_child ? ivec3(0) : sub - 2 * o;
    return -1 - ((b * 8 + k) * 8 + c.x + 2 * c.y + 4 * c.z);
}

int adf_brick_query(vec3 u, inout int level, inout int probes)
{
    vec4 info;
    return adf_brick_query_info(u, level, probes, info);
}

int adf_popcount8(int v)
{
    v = v - ((v >> 1) & 0x55);
    v = (v & 0x33) + ((v >> 2) & 0x33);
    return (v + (v >> 4)) & 0x0F;
}

// Atlas texel of a brick leaf's first corner (its 8 corners are the 2x2x2 texels
// from there) and the brick header.
ivec3 adf_brick_texel_of(int leaf, vec4 info)
{
    int h = -1 - leaf;
    int c = h & 7;
    int k = (h >> 3) & 7;
    int mask = int(info.b);
    int first = int(info.a);
    bool leaf_child = ((mask >> k) & 1) != 0;
    int cube = leaf_child ? first : first + 1 + adf_popcount8(~mask & ((1 << k) - 1) & 255);
    int corner = leaf_child ? k : c;
    int sx = (adf_brick_shifts >> 5) & 31;
    int sy = (adf_brick_shifts >> 10) & 31;
    int row = cube >> sx;
    ivec3 block = ivec3(cube & ((1 << sx) - 1), row & ((1 << sy) - 1), row >> sy);
    return block * 3 + ivec3(corner & 1, (corner >> 1) & 1, corner >> 2);
}

// The header of a brick leaf's brick.
vec4 adf_brick_header(int leaf)
{
    int b = (-1 - leaf) >> 6;
    return texelFetch(adf_brick_info, ivec2(b & ((1 << (adf_brick_shifts & 31)) - 1), b >> (adf_brick_shifts & 31)), 0);
}

ivec3 adf_brick_texel(int leaf, out vec4 info)
{
    info = adf_brick_header(leaf);
    return adf_brick_texel_of(leaf, info);
}

int adf_query(vec3 u, inout int level, inout int probes)
{
#if ADF_HAS_BRICK
    if (adf_brick_level >= 0) {
        return adf_brick_query(u, level, probes);
    }
#endif
#if ADF_HAS_TABLE
    ivec3 fine = adf_fine_cell(u);
#if !ADF_HAS_HASH
    // Every leaf is in the index grid (a grid layout of max level <= its grid level): one fetch.
    vec2 g0 = texelFetch(adf_grid, fine >> (adf_max_level - adf_grid_level), 0).rg;
    probes += 1;
    level = int(g0.g);
    return int(g0.r);
#else
    int lv = clamp(level, 0, adf_max_level);
    for (int i = 0; i < adf_max_level + 3; ++i) {
#if ADF_HAS_GRID
        if (lv <= adf_grid_level) {
            vec2 g = texelFetch(adf_grid, fine >> (adf_max_level - adf_grid_level), 0).rg;
            probes += 1;
            if (g.r >= 0.0) {
                level = int(g.g);
                return int(g.r);
            }
            lv = adf_grid_level + 1;  // deeper than the grid: continue in the hash
            continue;
        }
#endif
        int r = adf_hash_lookup(lv, fine >> (adf_max_level - lv), probes);
        if (r >= 0) {
            level = lv;
            return r;
        }
        lv = (r == ADF_ABSENT) ? lv - 1 : -r;
    }
#endif
#endif
    level = 0;
    return 0;  // unreachable for a valid pack
}

// Local coordinates of u in the leaf of `leaf_level` (exact in float32).
vec3 adf_local(vec3 u, int leaf_level)
{
    ivec3 c = adf_fine_cell(u) >> (adf_max_level - leaf_level);
    return clamp(clamp(u, 0.0, 1.0) * float(1 << leaf_level) - vec3(c), 0.0, 1.0);
}

// Corner distances of a leaf: lo = corners 0..3 (z = 0), hi = corners 4..7;
// within each, corner = dx + 2 dy. A brick leaf reads its 8 lattice points
// (an R16 texel reads as q / 65535; float32 bricks have lo = 0, range = 1).
void adf_table_corners(int leaf, out vec4 lo, out vec4 hi)  // leaf >= 0
{
    lo = texelFetch(adf_leaves, adf_texel(2 * leaf, adf_leaves_width), 0);
    hi = texelFetch(adf_leaves, adf_texel(2 * leaf + 1, adf_leaves_width), 0);
#if ADF_HAS_BRICK
    if (adf_brick_level >= 0) {
        // A brick layout's coarse leaf: 16-bit corners relative to its own range (float32: 0, 1).
        vec2 r = texelFetch(adf_coarse_info, adf_texel(leaf, adf_leaves_width / 2), 0).rg;
        lo = r.x + r.y * lo;
        hi = r.x + r.y * hi;
    }
#endif
}

#if ADF_HAS_BRICK
void adf_brick_corners(int leaf, vec4 info, out vec4 lo, out vec4 hi)  // leaf < 0, info: its brick's header
{
    ivec3 p = adf_brick_texel_of(leaf, info);
    lo = vec4(texelFetch(adf_bricks, p, 0).r, texelFetch(adf_bricks, p + ivec3(1, 0, 0), 0).r,
              texelFetch(adf_bricks, p + ivec3(0, 1, 0), 0).r, texelFetch(adf_bricks, p + ivec3(1, 1, 0), 0).r);
    hi = vec4(texelFetch(adf_bricks, p + ivec3(0, 0, 1), 0).r, texelFetch(adf_bricks, p + ivec3(1, 0, 1), 0).r,
              texelFetch(adf_bricks, p + ivec3(0, 1, 1), 0).r, texelFetch(adf_bricks, p + ivec3(1, 1, 1), 0).r);
    lo = info.r + info.g * lo;
    hi = info.r + info.g * hi;
}
#endif

void adf_corners(int leaf, out vec4 lo, out vec4 hi)
{
    if (leaf >= 0) {
        adf_table_corners(leaf, lo, hi);
        return;
    }
#if !ADF_HAS_BRICK
    lo = vec4(0.0);  // no brick leaves (handles < 0) in a pack compiled without them
    hi = vec4(0.0);
#else
    adf_brick_corners(leaf, adf_brick_header(leaf), lo, hi);
#endif
}

// QUERY and the leaf's corners at once: a brick leaf's header, which the query reads
// for the child mask, serves the corners too (adf_query then adf_corners fetch it twice).
int adf_leaf_at(vec3 u, inout int level, inout int probes, out vec4 lo, out vec4 hi)
{
#if ADF_HAS_BRICK
    if (adf_brick_level >= 0) {
        vec4 info;
        int leaf = adf_brick_query_info(u, level, probes, info);
        if (leaf < 0) {
            adf_brick_corners(leaf, info, lo, hi);
        } else {
            adf_table_corners(leaf, lo, hi);
        }
        return leaf;
    }
#endif
#if ADF_HAS_TABLE
    int leaf = adf_query(u, level, probes);
    adf_corners(leaf, lo, hi);
    return leaf;
#else
    lo = vec4(0.0);  // a program compiled for bricks only never gets here (llvmpipe would run it anyway)
    hi = vec4(0.0);
    return 0;
#endif
}

// Sheet leaves (core/sheets.py, core/sampling.py, adf_addon/gpu/sheet_masks.py): a leaf whose corners
// lie on both sides of a sheet also interpolates the signed distance to its sheet, x = sigma (v + T),
// and its field is min(trilinear(v), |trilinear(x)| - T) (T = adf_sheet_half). The 8-bit side mask of
// a leaf handle, 0 for a plain leaf (adf_sheet_split < 0: the ADF has no sheet leaves, nothing is fetched).
const int ADF_SHEET_SHIFT = 12;   // rows of 4096 texels (adf_addon.gpu.sheet_masks.WIDTH)

int adf_sheet_mask(int leaf)
{
    if (adf_sheet_split < 0) {
        return 0;
    }
    // Sparse: a table of 64-index blocks (0: no sheet leaf there, else 1 + its run after the table).
    int i = leaf >= 0 ? leaf : adf_sheet_split - 1 - leaf;
    int b = min(i >> 6, adf_sheet_table - 1);
    int run = int(texelFetch(adf_sheet_masks, ivec2(b & ((1 << ADF_SHEET_SHIFT) - 1), b >> ADF_SHEET_SHIFT), 0).r);
    if (run == 0) {
        return 0;
    }
    int k = adf_sheet_table + 64 * (run - 1) + (i & 63);
    return int(texelFetch(adf_sheet_masks, ivec2(k & ((1 << ADF_SHEET_SHIFT) - 1), k >> ADF_SHEET_SHIFT), 0).r);
}

// A sheet leaf's corners as signed distances to its sheet: sigma (v + T), sigma = -1 where the bit is set.
void adf_sheet_corners(int mask, inout vec4 lo, inout vec4 hi)
{
    vec4 s_lo = vec4(1.0) - 2.0 * vec4(ivec4(mask, mask >> 1, mask >> 2, mask >> 3) & 1);
    vec4 s_hi = vec4(1.0) - 2.0 * vec4(ivec4(mask >> 4, mask >> 5, mask >> 6, mask >> 7) & 1);
    lo = s_lo * (lo + adf_sheet_half);
    hi = s_hi * (hi + adf_sheet_half);
}

// Rim leaves (core/rims.py, adf_addon/gpu/sheet_masks.py): a leaf holding a sheet's rim has the code
// ADF_RIM_CODE + 4 r + bits in adf_sheet_masks (bit 0: mixed, a closed part reaches the leaf; bit 1: concave),
// and 24 texels from adf_rim_base + 24 r: x (signed distance to its sheet's plane), e1 and e2 (in-plane signed
// distances to the outline's lines) at corners 0..7. Its outline channel is e = max(e1, e2) (min where
// concave), its field min(trilinear(v), sqrt(x^2 + max(e, 0)^2) - T): beside a straight rim the distance to the
// shell of a half-plane, a lower bound of it beyond a convex vertex (core/sampling.py rim_field). The tracer
// draws a rim leaf's sheet itself where no closed part reaches it (trace.frag.glsl).
const int ADF_RIM_CODE = 256;

bool adf_rim_mixed(int code)
{
    return ((code - ADF_RIM_CODE) & 1) != 0;
}

float adf_rim_outline(float e1, float e2, int code)
{
    return ((code - ADF_RIM_CODE) & 2) != 0 ? min(e1, e2) : max(e1, e2);
}

float adf_rim_texel(int k)
{
    return texelFetch(adf_sheet_masks, ivec2(k & ((1 << ADF_SHEET_SHIFT) - 1), k >> ADF_SHEET_SHIFT), 0).r;
}

void adf_rim_quad(int k, out vec4 lo, out vec4 hi)
{
    lo = vec4(adf_rim_texel(k), adf_rim_texel(k + 1), adf_rim_texel(k + 2), adf_rim_texel(k + 3));
    hi = vec4(adf_rim_texel(k + 4), adf_rim_texel(k + 5), adf_rim_texel(k + 6), adf_rim_texel(k + 7));
}

void adf_rim_corners(
    int code, out vec4 x_lo, out vec4 x_hi, out vec4 e_lo, out vec4 e_hi, out vec4 f_lo, out vec4 f_hi)
{
    int k = adf_rim_base + 24 * ((code - ADF_RIM_CODE) >> 2);
    adf_rim_quad(k, x_lo, x_hi);
    adf_rim_quad(k + 8, e_lo, e_hi);
    adf_rim_quad(k + 16, f_lo, f_hi);
}

// A rim leaf's shell term from the interpolated x and outline channel e: sqrt(x^2 + max(e, 0)^2) - T.
float adf_rim_field(float x, float e)
{
    float ep = max(e, 0.0);
    return sqrt(x * x + ep * ep) - adf_sheet_half;
}

// d/dt of a rim leaf's field: the plain gradient, or where the shell term is the smaller
// (x grad x + e+ grad e) / length (e: e1 or e2, the one the max / min takes).
vec3 adf_rim_gradient(int code, vec4 lo, vec4 hi, vec3 t)
{
    vec4 x_lo, x_hi, e_lo, e_hi, f_lo, f_hi;
    adf_rim_corners(code, x_lo, x_hi, e_lo, e_hi, f_lo, f_hi);
    float x = trilinear(x_lo, x_hi, t);
    float e1 = trilinear(e_lo, e_hi, t);
    float e_raw = adf_rim_outline(e1, trilinear(f_lo, f_hi, t), code);
    float e = max(e_raw, 0.0);
    float len = sqrt(x * x + e * e);
    if (adf_rim_field(x, e_raw) < trilinear(lo, hi, t)) {
        vec3 ge = e_raw != e1 ? trilinear_gradient(f_lo, f_hi, t) : trilinear_gradient(e_lo, e_hi, t);
        return (x * trilinear_gradient(x_lo, x_hi, t) + e * ge) / max(len, 1e-30);
    }
    return trilinear_gradient(lo, hi, t);
}

float adf_distance(vec3 u, inout int level, out int leaf_level, inout int probes)
{
    int leaf = adf_query(u, level, probes);
    leaf_level = level;
    vec3 t = adf_local(u, level);
    vec4 lo, hi;
    adf_corners(leaf, lo, hi);
    float d = trilinear(lo, hi, t);
#if ADF_SHEETS  // compiled in only for an ADF with sheet or rim leaves (shading.interface.sheets_variant)
    if (adf_sheet_split >= 0) {  // uniform: an ADF without sheet leaves skips all sheet work
        int sheet = adf_sheet_mask(leaf);
        if (sheet >= ADF_RIM_CODE) {
            vec4 x_lo, x_hi, e_lo, e_hi, f_lo, f_hi;
            adf_rim_corners(sheet, x_lo, x_hi, e_lo, e_hi, f_lo, f_hi);
            float e = adf_rim_outline(trilinear(e_lo, e_hi, t), trilinear(f_lo, f_hi, t), sheet);
            d = min(d, adf_rim_field(trilinear(x_lo, x_hi, t), e));
        }
        else if (sheet != 0) {
            adf_sheet_corners(sheet, lo, hi);
            d = min(d, abs(trilinear(lo, hi, t)) - adf_sheet_half);
        }
    }
#endif
    // Outside the cube: distance to the cube added, like core.sampling.sample.
    return d + length(u - clamp(u, 0.0, 1.0)) * adf_size;
}

// d/dt (per unit of the cell's edge) of a sheet leaf's field min(trilinear(v), |trilinear(x)| - T):
// the plain gradient, or sign(x) times x's where the shell term is the smaller.
vec3 adf_sheet_gradient(int sheet, vec4 lo, vec4 hi, vec3 t)
{
    vec4 x_lo = lo;
    vec4 x_hi = hi;
    adf_sheet_corners(sheet, x_lo, x_hi);
    float x = trilinear(x_lo, x_hi, t);
    if (abs(x) - adf_sheet_half < trilinear(lo, hi, t)) {
        return (x < 0.0 ? -1.0 : 1.0) * trilinear_gradient(x_lo, x_hi, t);
    }
    return trilinear_gradient(lo, hi, t);
}

vec3 adf_gradient(vec3 u, inout int level, inout int probes)
{
    int leaf = adf_query(u, level, probes);
    vec3 t = adf_local(u, level);
    vec4 lo, hi;
    adf_corners(leaf, lo, hi);
    vec3 g = trilinear_gradient(lo, hi, t);
#if ADF_SHEETS  // compiled in only for an ADF with sheet leaves (shading.interface.sheets_variant)
    if (adf_sheet_split >= 0) {  // uniform: an ADF without sheet leaves skips all sheet work
        int sheet = adf_sheet_mask(leaf);
        if (sheet != 0) {
            g = sheet >= ADF_RIM_CODE ? adf_rim_gradient(sheet, lo, hi, t) : adf_sheet_gradient(sheet, lo, hi, t);
        }
    }
#endif
    return g * (float(1 << level) / adf_size);
}

// 24-bit packed normal: qx + 256 qy + 65536 qz, q = round(127 n) + 128.
vec3 adf_unpack_normal(float v)
{
    uint q = uint(v);
    return (vec3(float(q & 255u), float((q >> 8) & 255u), float(q >> 16)) - 128.0) / 127.0;
}

// Octahedral normal of a 16-bit code ox + 256 oy (8 bits each, 0..254).
vec3 adf_decode_oct16(int q)
{
    vec2 e = vec2(float(q & 255), float(q >> 8)) / 254.0 * 2.0 - 1.0;
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    float t = max(-n.z, 0.0);
    n.x += n.x >= 0.0 ? -t : t;
    n.y += n.y >= 0.0 ? -t : t;
    return normalize(n);
}

// The 8 corner normals of a leaf (adf_normal_mode 1: 2 texels of 4 packed
// normals; 2: 8 texels of float xyz; 3: oct16, 2 texels of 4 codes per leaf,
// or for a brick leaf its lattice points in adf_brick_normals). Each format is
// compiled only where ADF_NORMAL_FORMATS has its bit.
void adf_corner_normals(int leaf, out vec3 c[8])
{
    for (int k = 0; k < 8; ++k) {
        c[k] = vec3(0.0);  // a format compiled out (never asked for by a pack compiled for it)
    }
#if (ADF_NORMAL_FORMATS & 4) != 0
    if (adf_normal_mode == 3) {
        if (leaf >= 0) {
            vec4 a = texelFetch(adf_normals, adf_texel(2 * leaf, adf_normals_width), 0);
            vec4 b = texelFetch(adf_normals, adf_texel(2 * leaf + 1, adf_normals_width), 0);
            for (int k = 0; k < 4; ++k) {
                c[k] = adf_decode_oct16(int(a[k]));
                c[k + 4] = adf_decode_oct16(int(b[k]));
            }
            return;
        }
#if ADF_HAS_BRICK
        vec4 info;
        ivec3 p = adf_brick_texel(leaf, info);
        for (int k = 0; k < 8; ++k) {
            ivec3 off = ivec3(k & 1, (k >> 1) & 1, k >> 2);
            c[k] = adf_decode_oct16(int(texelFetch(adf_brick_normals, p + off, 0).r * 65535.0 + 0.5));
        }
#endif
        return;
    }
#endif
#if (ADF_NORMAL_FORMATS & 1) != 0
    if (adf_normal_mode == 1) {
        vec4 a = texelFetch(adf_normals, adf_texel(2 * leaf, adf_normals_width), 0);
        vec4 b = texelFetch(adf_normals, adf_texel(2 * leaf + 1, adf_normals_width), 0);
        for (int k = 0; k < 4; ++k) {
            c[k] = adf_unpack_normal(a[k]);
            c[k + 4] = adf_unpack_normal(b[k]);
        }
        return;
    }
#endif
#if (ADF_NORMAL_FORMATS & 2) != 0
    if (adf_normal_mode == 2) {
        for (int k = 0; k < 8; ++k) {
            c[k] = texelFetch(adf_normals, adf_texel(8 * leaf + k, adf_normals_width), 0).xyz;
        }
    }
#endif
}

// Trilinear blend of a leaf's 8 corner normals at local t, unit length ((0, 0, 1) where they cancel).
vec3 adf_blend_normals(vec3 c[8], vec3 t)
{
    vec3 x0 = mix(c[0], c[1], t.x);
    vec3 x1 = mix(c[2], c[3], t.x);
    vec3 x2 = mix(c[4], c[5], t.x);
    vec3 x3 = mix(c[6], c[7], t.x);
    vec3 n = mix(mix(x0, x1, t.y), mix(x2, x3, t.y), t.z);
    return dot(n, n) > 0.0 ? normalize(n) : vec3(0.0, 0.0, 1.0);
}

// Unit normal: trilinear blend of the leaf's 8 corner normals, which the
// normal texture makes continuous across coarse/fine leaf faces. Without a
// normal texture (adf_normal_mode 0) the normalised field gradient.
vec3 adf_smooth_normal(vec3 u, inout int level, inout int probes)
{
    if (adf_normal_mode == 0) {
        vec3 g = adf_gradient(u, level, probes);
        return dot(g, g) > 0.0 ? normalize(g) : vec3(0.0, 0.0, 1.0);
    }
    int leaf = adf_query(u, level, probes);
    vec3 t = adf_local(u, level);
#if ADF_SHEETS  // compiled in only for an ADF with sheet leaves (shading.interface.sheets_variant)
    if (adf_sheet_split >= 0) {  // uniform: an ADF without sheet leaves skips all sheet work
        int sheet = adf_sheet_mask(leaf);
        if (sheet != 0) {
            // The corner normals of a sheet leaf point away from the sheet on both sides and cancel.
            vec4 lo, hi;
            adf_corners(leaf, lo, hi);
            vec3 g = sheet >= ADF_RIM_CODE ? adf_rim_gradient(sheet, lo, hi, t) : adf_sheet_gradient(sheet, lo, hi, t);
            return dot(g, g) > 0.0 ? normalize(g) : vec3(0.0, 0.0, 1.0);
        }
    }
#endif
    vec3 c[8];
    adf_corner_normals(leaf, c);
    return adf_blend_normals(c, t);
}

// The tracer's normal at u in one query: adf_smooth_normal(u) where `smooth_normal`,
// adf_gradient(u) (not normalised) otherwise, the same values. Choosing
// between the two calls ran both queries on a SIMD rasteriser.
vec3 adf_normal(vec3 u, bool smooth_normal, inout int level, inout int probes)
{
    int leaf = adf_query(u, level, probes);
    vec3 t = adf_local(u, level);
    vec4 lo, hi;
    adf_corners(leaf, lo, hi);
    vec3 g = trilinear_gradient(lo, hi, t);
#if ADF_SHEETS  // as adf_gradient and adf_smooth_normal
    if (adf_sheet_split >= 0) {
        int sheet = adf_sheet_mask(leaf);
        if (sheet != 0) {
            g = sheet >= ADF_RIM_CODE ? adf_rim_gradient(sheet, lo, hi, t) : adf_sheet_gradient(sheet, lo, hi, t);
            if (smooth_normal) {  // a sheet leaf's corner normals cancel: its field's gradient
                return dot(g, g) > 0.0 ? normalize(g) : vec3(0.0, 0.0, 1.0);
            }
        }
    }
#endif
    g *= float(1 << level) / adf_size;
    if (smooth_normal && adf_normal_mode == 0) {
        return dot(g, g) > 0.0 ? normalize(g) : vec3(0.0, 0.0, 1.0);
    }
#if ADF_HAS_NORMALS
    if (smooth_normal) {
        vec3 c[8];
        adf_corner_normals(leaf, c);
        return adf_blend_normals(c, t);
    }
#endif
    return g;
}
