// The exact triangle test (docs/COLLISION_POLICY.md rule 7) and its adaptive orientation
// predicates: a double-precision filter with a proven error bound, then, only when the filter
// cannot decide, an exact evaluation in integer arithmetic.
#include "untangle/collision/triangle_test.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cassert>
#include <climits>
#include <cmath>
#include <cstdint>

namespace untangle {
namespace {

using Vec2 = glm::dvec2;

thread_local long long exactCount = 0;

// ---------------------------------------------------------------------------------------------
// The exact stage.
//
// A finite double is an integer times a power of two: x = m·2^e with m odd, or x = 0. With e0 the
// smallest such e among the coordinates of one call, each coordinate is X·2^e0 with the integer
// X = m·2^(e − e0), and the determinant is 2^(3·e0) (orient3d) or 2^(2·e0) (orient2d) times the
// same polynomial of the integers X: its sign is the sign of that integer polynomial. The
// polynomial is evaluated in n-limb two's complement, i.e. modulo 2^(32n). Sums, differences and
// products modulo 2^(32n) are exact ring operations, so the result is the true integer whenever it
// lies in [−2^(32n−1), 2^(32n−1)), whatever the intermediate values. With |X| < 2^B, differences
// are below 2^(B+1); orient3d's six monomials are below 2^(3B+3) each and their sum below
// 2^(3B+6), orient2d's sum below 2^(2B+3); so n = ⌈(3B+7)/32⌉ (or ⌈(2B+4)/32⌉) limbs suffice.
// For doubles B ≤ 1024 + 1074 = 2098, at most 197 limbs; mesh coordinates in metres need 6 to 12.

constexpr int kMaxLimbs = 200;
using Wide = std::array<uint32_t, kMaxLimbs>;  // only the first n limbs are used

// Arithmetic modulo 2^(32n) on little-endian limbs.
class Modular {
 public:
  explicit Modular(int limbs) : n_(limbs) {}

  // r = ±magnitude·2^shift.
  void set(Wide& r, uint64_t magnitude, bool negative, int shift) const {
    std::fill_n(r.begin(), n_, 0u);
    for (int at = shift; magnitude != 0;) {
      const int offset = at % 32;
      r[static_cast<size_t>(at / 32)] |= static_cast<uint32_t>(magnitude << offset);
      magnitude >>= 32 - offset;
      at += 32 - offset;
    }
    if (negative) sub(r, zero(), r);
  }
  void add(Wide& r, const Wide& x, const Wide& y) const {
    uint64_t carry = 0;
    for (size_t i = 0; i < static_cast<size_t>(n_); ++i) {
      carry += static_cast<uint64_t>(x[i]) + y[i];
      r[i] = static_cast<uint32_t>(carry);
      carry >>= 32;
    }
  }
  void sub(Wide& r, const Wide& x, const Wide& y) const {  // x + ~y + 1
    uint64_t carry = 1;
    for (size_t i = 0; i < static_cast<size_t>(n_); ++i) {
      carry += static_cast<uint64_t>(x[i]) + static_cast<uint32_t>(~y[i]);
      r[i] = static_cast<uint32_t>(carry);
      carry >>= 32;
    }
  }
  // r = x·y; r must not be x or y. (2^32 − 1)² + 2·(2^32 − 1) < 2^64: the sum cannot overflow.
  void mul(Wide& r, const Wide& x, const Wide& y) const {
    const size_t n = static_cast<size_t>(n_);
    std::fill_n(r.begin(), n, 0u);
    for (size_t i = 0; i < n; ++i) {
      if (x[i] == 0) continue;
      uint64_t carry = 0;
      for (size_t j = 0; i + j < n; ++j) {
        carry += static_cast<uint64_t>(x[i]) * y[j] + r[i + j];
        r[i + j] = static_cast<uint32_t>(carry);
        carry >>= 32;
      }
    }
  }
  int sign(const Wide& x) const {
    if (x[static_cast<size_t>(n_ - 1)] >> 31) return -1;
    return std::any_of(x.begin(), x.begin() + n_, [](uint32_t v) { return v != 0; }) ? 1 : 0;
  }

 private:
  const Wide& zero() const {
    static const Wide z{};
    return z;
  }
  int n_;
};

// x = ±magnitude·2^exponent with an odd magnitude below 2^53, or magnitude 0.
struct Binary {
  uint64_t magnitude = 0;
  int exponent = 0;
  bool negative = false;
};

Binary decompose(double x) {
  Binary b;
  if (x == 0.0) return b;
  // IEEE 754 binary64: a normal x is (2^52 + fraction)·2^(biased − 1075), a subnormal one
  // fraction·2^−1074 (x is finite here).
  const uint64_t bits = std::bit_cast<uint64_t>(x);
  const int biased = static_cast<int>((bits >> 52) & 0x7ff);
  const uint64_t fraction = bits & ((uint64_t{1} << 52) - 1);
  b.magnitude = biased ? fraction | (uint64_t{1} << 52) : fraction;
  b.exponent = biased ? biased - 1075 : -1074;
  const int zeros = std::countr_zero(b.magnitude);
  b.magnitude >>= zeros;
  b.exponent += zeros;
  b.negative = (bits >> 63) != 0;
  return b;
}

// The coordinates as integers X (see above) in `out`; returns the limb count for a polynomial that
// needs `bits(B)` bits, or 0 when a coordinate is not finite.
template <size_t N, typename Bits>
int toIntegers(const std::array<double, N>& x, Bits bits, std::array<Wide, N>& out) {
  std::array<Binary, N> b;
  int low = INT_MAX, high = INT_MIN;
  for (size_t i = 0; i < N; ++i) {
    if (!std::isfinite(x[i])) return 0;
    b[i] = decompose(x[i]);
    if (b[i].magnitude == 0) continue;
    low = std::min(low, b[i].exponent);
    high = std::max(high, static_cast<int>(std::bit_width(b[i].magnitude)) + b[i].exponent);
  }
  if (low == INT_MAX) low = high = 0;  // all zero
  const int limbs = std::max(1, (bits(high - low) + 31) / 32);  // |X| < 2^(high − low)
  assert(limbs <= kMaxLimbs);  // high − low ≤ 1024 + 1074 for finite doubles
  const Modular m(limbs);
  for (size_t i = 0; i < N; ++i) m.set(out[i], b[i].magnitude, b[i].negative, b[i].magnitude ? b[i].exponent - low : 0);
  return limbs;
}

// −det[a − d; b − d; c − d], the sign convention of orient3d().
int orient3dExact(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  ++exactCount;
  std::array<Wide, 12> v;
  const int limbs = toIntegers(std::array<double, 12>{a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z, d.x, d.y, d.z},
                               [](int B) { return 3 * B + 7; }, v);
  if (limbs == 0) return 0;
  const Modular m(limbs);
  Wide adx, ady, adz, bdx, bdy, bdz, cdx, cdy, cdz;
  m.sub(adx, v[0], v[9]), m.sub(ady, v[1], v[10]), m.sub(adz, v[2], v[11]);
  m.sub(bdx, v[3], v[9]), m.sub(bdy, v[4], v[10]), m.sub(bdz, v[5], v[11]);
  m.sub(cdx, v[6], v[9]), m.sub(cdy, v[7], v[10]), m.sub(cdz, v[8], v[11]);
  Wide p, q, minor, term, det;
  m.mul(p, bdx, cdy), m.mul(q, bdy, cdx), m.sub(minor, p, q), m.mul(det, adz, minor);
  m.mul(p, cdx, ady), m.mul(q, cdy, adx), m.sub(minor, p, q), m.mul(term, bdz, minor), m.add(det, det, term);
  m.mul(p, adx, bdy), m.mul(q, ady, bdx), m.sub(minor, p, q), m.mul(term, cdz, minor), m.add(det, det, term);
  return -m.sign(det);
}

// (b − a) × (c − a), the sign convention of orient2d().
int orient2dExact(const Vec2& a, const Vec2& b, const Vec2& c) {
  ++exactCount;
  std::array<Wide, 6> v;
  const int limbs = toIntegers(std::array<double, 6>{a.x, a.y, b.x, b.y, c.x, c.y}, [](int B) { return 2 * B + 4; }, v);
  if (limbs == 0) return 0;
  const Modular m(limbs);
  Wide bax, bay, cax, cay, p, q, det;
  m.sub(bax, v[2], v[0]), m.sub(bay, v[3], v[1]), m.sub(cax, v[4], v[0]), m.sub(cay, v[5], v[1]);
  m.mul(p, bax, cay), m.mul(q, bay, cax), m.sub(det, p, q);
  return m.sign(det);
}

// ---------------------------------------------------------------------------------------------
// The double filter.
//
// u = 2^-53 is double's unit roundoff: an operation returns its exact result times (1 + δ),
// |δ| ≤ u, except that a product in the subnormal range may instead be off by up to 2^-1075
// (sums and differences that land there are exact).
//
// orient3d(a, b, c, d) is the sign of D = w·(u × v) with u = b − a, v = c − a, w = d − a:
// D = w.x·(u.y·v.z − u.z·v.y) + w.y·(u.z·v.x − u.x·v.z) + w.z·(u.x·v.y − u.y·v.x). Each of its six
// monomials goes through at most 8 roundings (3 differences, 2 products, 1 subtraction,
// 2 additions), so |D̂ − D| ≤ γ8·P with γ8 = 8u/(1 − 8u) and P the sum of the monomials'
// magnitudes. The computed permanent P̂ (the same expression over absolute values) has at most
// 8 roundings per monomial too, so P ≤ P̂/(1 − γ8) and |D̂ − D| ≤ 8u/(1 − 16u)·P̂ < 9u·(1 − u)²·P̂,
// which leaves room for the two roundings of the bound itself. A subnormal product u_j·v_k adds
// at most 2^-1075 times |w_i|, a subnormal product with w_i at most 2^-1075; both are far below
// 2^-1000·(1 + |w.x| + |w.y| + |w.z|). When an operation overflows, the permanent (which bounds
// |D̂| operation by operation, rounding being monotonic) is infinite or NaN: no comparison succeeds
// and the exact stage decides. The cross product and its permanents can be shared by every w
// tested against the same u and v (a triangle's plane against several points).
//
// orient2d: D = bax·cay − bay·cax, at most 4 roundings per monomial (2 differences, 1 product,
// 1 subtraction): |D̂ − D| ≤ 4u/(1 − 8u)·P̂ < 5u·(1 − u)²·P̂, plus at most 2·2^-1075 for
// subnormal products.

constexpr double kU = 0x1p-53;
constexpr double kRelative3 = 9.0 * kU;
constexpr double kRelative2 = 5.0 * kU;
constexpr double kAbsolute = 0x1p-1000;

// cross(u, v) in double, and for each component the sum of its two products' magnitudes.
struct Cross {
  Vec3 value, size;
};
inline Cross crossOf(const Vec3& u, const Vec3& v) {
  const double yz = u.y * v.z, zy = u.z * v.y, zx = u.z * v.x, xz = u.x * v.z, xy = u.x * v.y, yx = u.y * v.x;
  return {Vec3(yz - zy, zx - xz, xy - yx),
          Vec3(std::abs(yz) + std::abs(zy), std::abs(zx) + std::abs(xz), std::abs(xy) + std::abs(yx))};
}
// The sign of w·cross(u, v) when the filter can decide it, else 0 (undecided, or zero).
inline int filtered(const Vec3& w, const Cross& n) {
  const double det = w.x * n.value.x + w.y * n.value.y + w.z * n.value.z;
  const double ax = std::abs(w.x), ay = std::abs(w.y), az = std::abs(w.z);
  const double permanent = ax * n.size.x + ay * n.size.y + az * n.size.z;
  const double bound = kRelative3 * permanent + kAbsolute * (1.0 + ax + ay + az);
  return det > bound ? 1 : det < -bound ? -1 : 0;
}

// orient3d(p, q, r, x) for many x: the plane's cross product is computed once.
class Plane {
 public:
  Plane(const Vec3& p, const Vec3& q, const Vec3& r) : p_(p), q_(q), r_(r), n_(crossOf(q - p, r - p)) {}
  int side(const Vec3& x) const {
    const int s = filtered(x - p_, n_);
    return s != 0 ? s : orient3dExact(p_, q_, r_, x);
  }

 private:
  const Vec3 &p_, &q_, &r_;
  Cross n_;
};

inline bool sameStrictSign(int x, int y, int z) { return (x > 0 && y > 0 && z > 0) || (x < 0 && y < 0 && z < 0); }

// The point dropped to the coordinate plane without `axis`.
inline Vec2 drop(const Vec3& v, int axis) { return axis == 0 ? Vec2(v.y, v.z) : axis == 1 ? Vec2(v.x, v.z) : Vec2(v.x, v.y); }

// Closed 2D segments [a, b] and [c, d], either possibly a point.
bool onSegment2d(const Vec2& a, const Vec2& b, const Vec2& p) {  // p collinear with a, b
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y && p.y <= std::max(a.y, b.y);
}
bool segmentsIntersect2d(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const int d1 = orient2d(c, d, a), d2 = orient2d(c, d, b), d3 = orient2d(a, b, c), d4 = orient2d(a, b, d);
  if (d1 * d2 < 0 && d3 * d4 < 0) return true;  // a proper crossing
  return (d1 == 0 && onSegment2d(c, d, a)) || (d2 == 0 && onSegment2d(c, d, b)) || (d3 == 0 && onSegment2d(a, b, c)) ||
         (d4 == 0 && onSegment2d(a, b, d));
}

// Closed 2D segment [a, b] and closed, non-degenerate 2D triangle (p, q, r): a is inside, or the
// segment meets an edge (if a is outside and the segment reaches the triangle, it crosses the
// boundary).
bool segmentTriangle2d(const Vec2& a, const Vec2& b, const Vec2& p, const Vec2& q, const Vec2& r) {
  const int s1 = orient2d(p, q, a), s2 = orient2d(q, r, a), s3 = orient2d(r, p, a);
  if ((s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0)) return true;
  return segmentsIntersect2d(a, b, p, q) || segmentsIntersect2d(a, b, q, r) || segmentsIntersect2d(a, b, r, p);
}

// Closed 3D segments [a, b] and [c, d], either possibly a point. Non-coplanar segments are apart.
// Coplanar ones are compared in the three coordinate planes: a projection of intersecting sets
// intersects, and at least one of the three is one-to-one on the plane (or line) holding all four
// points (drop an axis along which that plane's normal, or that line's direction, does not lie).
bool segmentsIntersect3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  if (orient3d(a, b, c, d) != 0) return false;
  for (int axis = 0; axis < 3; ++axis)
    if (!segmentsIntersect2d(drop(a, axis), drop(b, axis), drop(c, axis), drop(d, axis))) return false;
  return true;
}

// A coordinate axis whose dropping keeps triangle (p, q, r) non-degenerate (the normal's component
// along it is not zero), trying the largest approximate component first; −1 when the triangle is
// degenerate (its three points collinear or equal).
int projectionAxis(const Vec3& p, const Vec3& q, const Vec3& r) {
  const Vec3 n = glm::abs(glm::cross(q - p, r - p));
  const int first = n.x >= n.y && n.x >= n.z ? 0 : n.y >= n.z ? 1 : 2;
  for (int k = 0; k < 3; ++k) {
    const int axis = (first + k) % 3;
    if (orient2d(drop(p, axis), drop(q, axis), drop(r, axis)) != 0) return axis;
  }
  return -1;
}

// Closed segment [a, b] and closed triangle (p, q, r), with sa, sb the orientations of a and b
// against the triangle's plane (orient3d(p, q, r, ·)).
bool edgeMeetsTriangle(const Vec3& a, const Vec3& b, int sa, int sb, const Vec3& p, const Vec3& q, const Vec3& r) {
  if ((sa > 0 && sb > 0) || (sa < 0 && sb < 0)) return false;
  if (sa == 0 && sb == 0) {
    // The segment lies in the triangle's plane, or the triangle is degenerate.
    const int axis = projectionAxis(p, q, r);
    if (axis < 0)  // a degenerate triangle is the union of its edges
      return segmentsIntersect3d(a, b, p, q) || segmentsIntersect3d(a, b, q, r) || segmentsIntersect3d(a, b, r, p);
    // All five points lie in one plane, and dropping `axis` is one-to-one on it.
    return segmentTriangle2d(drop(a, axis), drop(b, axis), drop(p, axis), drop(q, axis), drop(r, axis));
  }
  // The triangle is not degenerate and the segment reaches its plane at one point (an end when
  // one of sa, sb is 0). The line through the segment meets the closed triangle when it passes
  // each edge on the same side, or touches it: orient3d(a, b, p, q), orient3d(a, b, q, r) and
  // orient3d(a, b, r, p), here with the differences from a computed once.
  const Vec3 u = b - a, pa = p - a, qa = q - a, ra = r - a;
  int s1 = filtered(qa, crossOf(u, pa));
  if (s1 == 0) s1 = orient3dExact(a, b, p, q);
  int s2 = filtered(ra, crossOf(u, qa));
  if (s2 == 0) s2 = orient3dExact(a, b, q, r);
  if (s1 * s2 < 0) return false;
  int s3 = filtered(pa, crossOf(u, ra));
  if (s3 == 0) s3 = orient3dExact(a, b, r, p);
  return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

}  // namespace

int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const int s = filtered(d - a, crossOf(b - a, c - a));
  return s != 0 ? s : orient3dExact(a, b, c, d);
}

int orient2d(const Vec2& a, const Vec2& b, const Vec2& c) {
  const double left = (b.x - a.x) * (c.y - a.y), right = (b.y - a.y) * (c.x - a.x);
  const double det = left - right;
  const double bound = kRelative2 * (std::abs(left) + std::abs(right)) + kAbsolute;
  if (det > bound) return 1;
  if (det < -bound) return -1;
  return orient2dExact(a, b, c);
}

long long exactOrientationCount() { return exactCount; }

bool segmentTriangle(const Vec3& a, const Vec3& b, const Vec3& p, const Vec3& q, const Vec3& r) {
  const Plane plane(p, q, r);
  return edgeMeetsTriangle(a, b, plane.side(a), plane.side(b), p, q, r);
}

bool trianglesIntersect(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0, const Vec3& b1,
                        const Vec3& b2) {
  // Plane rejection first (Guigue–Devillers' opening test): all of one triangle strictly on one
  // side of the other's plane. The signs are reused by the edge tests.
  const Plane pb(b0, b1, b2);
  const int d0 = pb.side(a0), d1 = pb.side(a1), d2 = pb.side(a2);
  if (sameStrictSign(d0, d1, d2)) return false;
  const Plane pa(a0, a1, a2);
  const int e0 = pa.side(b0), e1 = pa.side(b1), e2 = pa.side(b2);
  if (sameStrictSign(e0, e1, e2)) return false;
  return edgeMeetsTriangle(a0, a1, d0, d1, b0, b1, b2) || edgeMeetsTriangle(a1, a2, d1, d2, b0, b1, b2) ||
         edgeMeetsTriangle(a2, a0, d2, d0, b0, b1, b2) || edgeMeetsTriangle(b0, b1, e0, e1, a0, a1, a2) ||
         edgeMeetsTriangle(b1, b2, e1, e2, a0, a1, a2) || edgeMeetsTriangle(b2, b0, e2, e0, a0, a1, a2);
}

}  // namespace untangle
