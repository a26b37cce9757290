// Shared by the passes that read the line segment map: least-squares geometry of a run from its
// centred second moments.

// Principal axis of the moments (xx, xy, yy), oriented along `toward` (the layer direction).
vec2 fittedDirection(vec3 cov, vec2 toward) {
  float half_ = (cov.x - cov.z) * 0.5;
  float lam = (cov.x + cov.z) * 0.5 + sqrt(half_ * half_ + cov.y * cov.y);
  vec2 a = vec2(cov.y, lam - cov.x);
  vec2 b = vec2(lam - cov.z, cov.y);
  vec2 v = (a.x * a.x + a.y * a.y) >= (b.x * b.x + b.y * b.y) ? a : b;
  float norm = sqrt(v.x * v.x + v.y * v.y);
  v = norm <= 1e-12 ? toward : v / norm;
  return (v.x * toward.x + v.y * toward.y) < 0.0 ? -v : v;
}

// Smallest eigenvalue of the moments: the squared residual across the line, summed.
float residual(vec3 cov) {
  float half_ = (cov.x - cov.z) * 0.5;
  return (cov.x + cov.z) * 0.5 - sqrt(half_ * half_ + cov.y * cov.y);
}
