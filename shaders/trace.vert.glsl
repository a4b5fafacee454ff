/* Box proxy of the ADF: the unit cube of u space, so every pixel the ADF's
 * AABB covers runs the sphere tracer once. The host culls back faces, or
 * front faces when the near plane cuts into the box (camera inside), so a
 * pixel gets exactly one fragment either way. */

void main()
{
  gl_Position = params.u_to_clip * vec4(pos, 1.0);
}
