// Math types of untangle: GLM in double precision.
//
// Kinematics run in double so that the poses we test are the poses an exact (double precision)
// checker computes from the same file; geometry that crosses into Embree is converted to float
// at that boundary only. Units: metres, seconds, radians.
#pragma once

#include <cmath>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace untangle {

using Vec3 = glm::dvec3;
using Vec4 = glm::dvec4;
using Quat = glm::dquat;  // GLM's constructor order is (w, x, y, z); glTF stores (x, y, z, w)
using Mat3 = glm::dmat3;
using Mat4 = glm::dmat4;  // column-major: m[column][row]

constexpr double kPi = 3.14159265358979323846;

constexpr double degrees(double radians) { return radians * (180.0 / kPi); }
constexpr double radians(double degrees) { return degrees * (kPi / 180.0); }

/// A quaternion from glTF's component order (x, y, z, w).
inline Quat quatFromXyzw(double x, double y, double z, double w) { return Quat(w, x, y, z); }

/// Local transform of a node: translation, rotation (unit quaternion), scale. The matrix is T·R·S.
struct Transform {
  Vec3 translation{0.0};
  Quat rotation{1.0, 0.0, 0.0, 0.0};
  Vec3 scale{1.0};

  Mat4 matrix() const;
};

/// T·R·S as one matrix, written out so that no intermediate matrix products are formed.
inline Mat4 Transform::matrix() const {
  const Mat3 r = glm::mat3_cast(rotation);
  Mat4 m(1.0);
  for (int c = 0; c < 3; ++c) m[c] = Vec4(r[c] * scale[c], 0.0);
  m[3] = Vec4(translation, 1.0);
  return m;
}

/// Rotation by `angle` radians about the unit vector `axis` (right-hand rule).
inline Quat axisAngle(const Vec3& axis, double angle) { return glm::angleAxis(angle, axis); }

/// A unit vector perpendicular to the non-zero vector `a`: a × X, or a × Y when `a` is within
/// about 26° of ±X, normalized. Deterministic (the same `a` always gives the same vector), not
/// continuous in `a`.
inline Vec3 anyPerpendicular(const Vec3& a) {
  const Vec3 helper = std::abs(a.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  return glm::normalize(glm::cross(a, helper));
}

/// The minimal rotation (swing) taking unit vector `from` onto unit vector `to`.
inline Quat swingBetween(const Vec3& from, const Vec3& to) {
  const double d = glm::dot(from, to);
  if (d < -1.0 + 1e-12) return glm::angleAxis(kPi, anyPerpendicular(from));  // opposite: half a turn
  const Vec3 axis = glm::cross(from, to);
  return glm::normalize(Quat(1.0 + d, axis.x, axis.y, axis.z));
}

/// The angle (radians, in [0, π]) of the rotation between unit quaternions a and b; accurate near
/// 0, where the acos of their dot product is not.
inline double angleBetween(const Quat& a, const Quat& b) {
  const Quat d = glm::conjugate(a) * b;
  return 2.0 * std::atan2(glm::length(Vec3(d.x, d.y, d.z)), std::abs(d.w));
}

/// The axes of a world (or local) matrix: its first three columns normalized (improper when the
/// matrix mirrors).
inline Mat3 axesOf(const Mat4& m) { return Mat3(glm::normalize(Vec3(m[0])), glm::normalize(Vec3(m[1])), glm::normalize(Vec3(m[2]))); }

/// The rotation of a world (or local) matrix: its first three columns normalized, as a quaternion.
/// Exact for rotation · positive per-axis scale (what T·R·S chains give without non-uniform
/// parent scales); for a sheared linear part it is an approximation. Mirrored matrices
/// (negative determinant) have no rotation: do not pass them.
inline Quat rotationOf(const Mat4& m) { return glm::quat_cast(axesOf(m)); }

/// The mean length scale of a linear map, |det m|^(1/3): σ for a rotation times a uniform scale σ
/// (mirrored or not), the geometric mean of the axis scales otherwise. Used to turn the skin offset
/// D into a local distance and to scale capsule radii.
inline double volumeScale(const Mat3& m) { return std::cbrt(std::abs(glm::determinant(m))); }

/// Transforms a point by an affine matrix.
inline Vec3 transformPoint(const Mat4& m, const Vec3& p) { return Vec3(m * Vec4(p, 1.0)); }

}  // namespace untangle
