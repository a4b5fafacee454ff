/* Edge colour = the level of the cell it bounds, same palette as the tracer's levels view. */

void main()
{
  frag_color = vec4(palette_level(int(v_level + 0.5)), 1.0);
}
