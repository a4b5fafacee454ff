/* The operations of an ADF operation stack on field values (adf_addon/fields: boolean.py, offset.py, shell.py,
 * morph.py compute the same on the CPU for the bake; change both together). Each is 1-Lipschitz in its operands,
 * so the combined field is no steeper than its steepest operand and a sphere step on it stays safe. */

/* Quadratic smooth minimum with blend radius r (the plain min at r <= 0): its fillet is at most r/4 deep. */
float stack_smin(float a, float b, float r)
{
  if (r <= 0.0) {
    return min(a, b);
  }
  float h = max(r - abs(a - b), 0.0) / r;
  return min(a, b) - 0.25 * r * h * h;
}

float stack_union(float f, float g, float blend) { return stack_smin(f, g, blend); }
float stack_intersection(float f, float g, float blend) { return -stack_smin(-f, -g, blend); }
float stack_difference(float f, float g, float blend) { return -stack_smin(-f, g, blend); }
float stack_offset(float f, float distance) { return f - distance; }

/* side 0 inward (the solid's skin), 1 outward (a skin around it), 2 centred on the surface. */
float stack_shell(float f, float thickness, int side)
{
  if (side == 0) {
    return max(f, -f - thickness);
  }
  if (side == 1) {
    return max(-f, f - thickness);
  }
  return abs(f) - 0.5 * thickness;
}

float stack_morph(float f, float g, float t) { return (1.0 - t) * f + t * g; }

/* The same on values with their gradients (x: the value, yzw: its gradient), for a hit's normal where several
 * operands shape the field: the chain rule through each step, so the normal needs one read per operand, not
 * four per operand for central differences. The smooth minimum's derivatives are 1 - h/2 and h/2. */
vec4 stack_smin_d(vec4 a, vec4 b, float r)
{
  vec4 lo = a.x <= b.x ? a : b;
  vec4 hi = a.x <= b.x ? b : a;
  if (r <= 0.0) {
    return lo;
  }
  float h = max(r - (hi.x - lo.x), 0.0) / r;
  return vec4(lo.x - 0.25 * r * h * h, (1.0 - 0.5 * h) * lo.yzw + 0.5 * h * hi.yzw);
}

vec4 stack_union_d(vec4 f, vec4 g, float blend) { return stack_smin_d(f, g, blend); }
vec4 stack_intersection_d(vec4 f, vec4 g, float blend) { return -stack_smin_d(-f, -g, blend); }
vec4 stack_difference_d(vec4 f, vec4 g, float blend) { return -stack_smin_d(-f, g, blend); }
vec4 stack_offset_d(vec4 f, float distance) { return vec4(f.x - distance, f.yzw); }

vec4 stack_shell_d(vec4 f, float thickness, int side)
{
  if (side == 0) {
    return f.x >= -f.x - thickness ? f : vec4(-f.x - thickness, -f.yzw);
  }
  if (side == 1) {
    return -f.x >= f.x - thickness ? -f : vec4(f.x - thickness, f.yzw);
  }
  return vec4(abs(f.x) - 0.5 * thickness, (f.x >= 0.0 ? 1.0 : -1.0) * f.yzw);
}

vec4 stack_morph_d(vec4 f, vec4 g, float t) { return (1.0 - t) * f + t * g; }

/* The leaf of one operand that a ray read last, kept along the ray (stack_trip): over the ray's span [ta, tb]
 * through it the operand's field is the trilinear of its corners (lo, hi: the operand's own units) at the leaf
 * coordinates l0 + t * l1, so reading it again there needs no fetch; beyond the span it lies within the corners'
 * range, widened by the distance to the span (1-Lipschitz). A point read (outside the operand's cube, or an
 * operand with sheets, whose field is not its corners' trilinear) has ta = tb = its t and every corner its
 * value; an operand never read has ta = tb = -STACK_BIG (unbounded). */
struct StackLeaf {
  vec4 lo;
  vec4 hi;
  vec3 l0;
  vec3 l1;
  float ta;
  float tb;
  int level;
  int operand;
};

/* The operand a stack's field equals near a point, where the steps say so (stack_trip): the field is that
 * operand's times sign (-1: a cutter's), less shift, for reach (ray parameter) along the ray; its leaf there is
 * the one the trip read and kept (StackLeaf: not copied here, for a march carries what it keeps from trip to trip
 * and llvmpipe pays for every value of it). operand -1: none (several operands shape the field here, or a shell
 * or morph follows). floor: where the field is an operand's stand-in (far from its box), a lower bound of the
 * field for reach on (-STACK_BIG elsewhere). */
struct StackSole {
  int operand;
  float sign;
  float shift;
  float reach;
  float floor;
};

/* Bounds [lo, hi] of a step's result from bounds of its inputs (stack_field decides with them which operands it
 * must read; adf_addon/shading/stack_program.py). STACK_BIG stands for "unbounded": never added to itself. */
const float STACK_BIG = 1.0e30;

void stack_shell_bounds(inout float lo, inout float hi, float thickness, int side)
{
  float nl, nh;
  if (side == 0) { /* max(f, -f - t) */
    nl = max(lo, -hi - thickness);
    nh = max(hi, -lo - thickness);
  }
  else if (side == 1) { /* max(-f, f - t) */
    nl = max(-hi, lo - thickness);
    nh = max(-lo, hi - thickness);
  }
  else { /* |f| - t / 2 */
    nl = (lo > 0.0 ? lo : (hi < 0.0 ? -hi : 0.0)) - 0.5 * thickness;
    nh = max(abs(lo), abs(hi)) - 0.5 * thickness;
  }
  lo = max(nl, -STACK_BIG);
  hi = min(nh, STACK_BIG);
}

void stack_morph_bounds(inout float lo, inout float hi, float g_lo, float g_hi, float t)
{
  /* An unbounded side stays unbounded (-BIG and +BIG must not cancel). */
  lo = lo <= -0.5 * STACK_BIG || g_lo <= -0.5 * STACK_BIG ? -STACK_BIG : (1.0 - t) * lo + t * g_lo;
  hi = hi >= 0.5 * STACK_BIG || g_hi >= 0.5 * STACK_BIG ? STACK_BIG : (1.0 - t) * hi + t * g_hi;
}
