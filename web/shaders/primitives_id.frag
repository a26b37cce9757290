// Pass "primitives.map": writes the segment id of a point of primitives_points.vert.
flat in int v_id;
out ivec4 o_id;

void main() {
  o_id = ivec4(v_id);
}
