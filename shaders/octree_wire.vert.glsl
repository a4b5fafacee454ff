/* Octree cell edges as lines (Fig. 4.1a): one vertex per edge end, u space. */

void main()
{
  v_level = level;
  gl_Position = u_to_clip * vec4(pos, 1.0);
}
