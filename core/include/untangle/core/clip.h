// Clip: keyframe tracks with glTF 2.0 animation semantics (glTF 2.0 specification, Appendix C),
// so that any glTF viewer replays exactly what untangle sampled and checked.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "untangle/core/pose.h"
#include "untangle/core/skeleton.h"

namespace untangle {

enum class Interpolation { Step, Linear, CubicSpline };
enum class TrackPath { Translation, Rotation, Scale, Weights };

/// Components per key value: 3 (translation, scale), 4 (rotation, glTF order x, y, z, w), or the
/// morph target count (weights).
int componentCount(TrackPath path, int morphTargets = 0);

/// One animation channel with its sampler. Values are flat, `components` per key. For
/// CUBICSPLINE, `inTangents` and `outTangents` have the same layout as `values` (tangents are
/// derivatives per second, as glTF stores them); for other modes they are empty.
struct Track {
  int node = -1;
  TrackPath path = TrackPath::Rotation;
  Interpolation interpolation = Interpolation::Linear;
  int components = 4;
  std::vector<double> times;  ///< strictly increasing, seconds
  std::vector<double> values;
  std::vector<double> inTangents;
  std::vector<double> outTangents;

  int keyCount() const { return static_cast<int>(times.size()); }
  std::span<const double> value(int key) const {
    return {values.data() + static_cast<size_t>(key * components), static_cast<size_t>(components)};
  }
};

/// Samples `track` at time `t` into `out` (size = track.components), exactly as glTF defines:
/// before the first key the first value, after the last key the last value; STEP holds the last
/// key with t_k ≤ t; LINEAR lerps (rotations: shortest-arc slerp of normalized keys);
/// CUBICSPLINE evaluates the Hermite spline with tangents scaled by t_{k+1} − t_k. Rotation
/// results are normalized.
///
/// `blend` Nlerp plays LINEAR rotations as many players do instead (Blender's quaternion curves,
/// ozz-animation): the shortest-arc lerp of the two keys, normalized. It passes through the same
/// rotations as the slerp, but at other times, so two joints turning together take other poses.
enum class RotationBlend { Slerp, Nlerp };
void sampleTrack(const Track& track, double t, std::span<double> out, RotationBlend blend = RotationBlend::Slerp);

/// Catmull-Rom tangent (per second) at key k for non-uniform key times:
/// (v[k+1] − v[k−1]) / (t[k+1] − t[k−1]) inside, one-sided differences at the ends, zero for a
/// single key. For rotations the neighbours are first put on key k's hemisphere.
void catmullRomTangent(const Track& track, int key, std::span<double> out);

/// Turns `track` into CUBICSPLINE with Catmull-Rom tangents at every key (the "cubic" option).
void makeCatmullRom(Track& track);

/// Two times closer than this are one key time: a file stores times as float, so a key meant for
/// the frame at t lies within float's rounding of t (2·FLT_EPSILON·|t|: 7 µs at 30 s; 1 µs at least).
double timeTolerance(double t);

/// The time a glTF file (times as float) can hold for a key meant for `t`: the float at or before
/// it, so that a STEP key there takes effect at t itself, and what is checked at t is what plays.
double storedTime(double t);

/// Inserts a key at `time` (which must not be an existing key time) with `value`. Existing keys
/// and their tangents are not touched. In a CUBICSPLINE track the new key gets Catmull-Rom
/// tangents from its neighbours. A rotation value is put on the hemisphere of the key before it,
/// so the shortest-arc path follows the neighbours. Returns the new key's index.
int insertKey(Track& track, double time, std::span<const double> value);

/// Inserts a key at `time` (not an existing key time) on the curve as it is, so that the track plays
/// as before: the sampled value; in a CUBICSPLINE track with the curve's own derivative as both
/// tangents (exact for translations, scales and weights; for rotations, whose key values are unit
/// quaternions, the normalized curve's value and derivative: equal to second order). Unlike
/// insertKey, for callers that add keys only to change them afterwards (repair's layers).
void splitTrack(Track& track, double time);

/// An animation: tracks of node rotations, translations, scales and morph weights.
struct Clip {
  std::string name;
  std::vector<Track> tracks;

  /// Smallest / largest key time over all tracks (0 for a clip without keys).
  double startTime() const;
  double endTime() const;
  /// Every key time of every track, sorted, each once.
  std::vector<double> keyTimes() const;
  /// Index of the track driving (node, path), -1 when there is none.
  int findTrack(int node, TrackPath path) const;
};

/// True when `times` holds t to within 1 µs (key times are stored as float: a time that close to a
/// key is that key).
bool containsTime(std::span<const double> times, double t);

/// The pose at time t: every node at its rest TRS, then each translation, rotation, scale and
/// weights track applied to its node. `pose` is resized as needed.
void samplePose(const Clip& clip, const Skeleton& skeleton, double t, Pose& pose, RotationBlend blend = RotationBlend::Slerp);

/// Sample times t0 + i / (fps · substeps) for i = 0, 1, … computed from i (no accumulated drift),
/// up to and including `end`; the exact end time is always the last sample (a grid time within
/// 1e-9 s of the end is replaced by it). fps > 0, substeps ≥ 1.
std::vector<double> sampleTimes(double start, double end, double fps, int substeps = 1);

}  // namespace untangle
