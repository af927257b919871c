#include "core/types.h"

#include "core/error.h"

namespace terracut {

Quat toolFrame(const Vec3& normal, const Vec3& width_axis) {
  const double nn = normal.norm();
  if (!(nn > 1e-12)) throw Error("tool normal has zero length");
  const Vec3 z = normal / nn;
  Vec3 x = width_axis - width_axis.dot(z) * z;
  const double xn = x.norm();
  if (!(xn > 1e-9)) throw Error("tool width_axis is parallel to the normal");
  x /= xn;
  const Vec3 y = z.cross(x);
  Mat3 r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return Quat(r).normalized();
}

}  // namespace terracut
