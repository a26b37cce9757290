// Pass "merge.mark" (points from merge_mark.vert): this segment is some segment's successor.
out ivec4 o_mark;

void main() {
  o_mark = ivec4(1, 0, 0, 0);
}
