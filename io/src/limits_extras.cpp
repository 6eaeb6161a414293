#include "limits_extras.h"

#include "untangle/io/gltf.h"

#include <cmath>

namespace untangle::io {

Result<JointLimits> limitsFromJson(const nlohmann::ordered_json& j, const std::string& where) {
  if (j.is_string() && j == "free") return JointLimits::free();
  if (j.is_string() && j == "fixed") return JointLimits::fixed();
  if (!j.is_array() || j.empty() || j.size() > 3)
    return Error{where + ": expected \"free\", \"fixed\" or a list of 1 to 3 axes"};
  std::vector<DofAxis> axes;
  for (const auto& a : j) {
    if (!a.is_object() || !a.contains("axis") || !a["axis"].is_array() || a["axis"].size() != 3 ||
        !a.value("min", nlohmann::ordered_json()).is_number() || !a.value("max", nlohmann::ordered_json()).is_number())
      return Error{where + ": each axis needs \"axis\": [x, y, z], \"min\" and \"max\" in degrees"};
    Vec3 axis(0.0);
    for (int c = 0; c < 3; ++c) {
      if (!a["axis"][static_cast<size_t>(c)].is_number()) return Error{where + ": axis components must be numbers"};
      axis[c] = a["axis"][static_cast<size_t>(c)].get<double>();
    }
    const double lo = a["min"].get<double>(), hi = a["max"].get<double>();
    if (!(glm::length(axis) > 1e-9) || !std::isfinite(lo) || !std::isfinite(hi) || lo > hi || lo < -180 || hi > 180)
      return Error{where + ": an axis must be non-zero with -180 <= min <= max <= 180"};
    axis = glm::normalize(axis);
    for (const DofAxis& other : axes)
      if (std::abs(glm::dot(other.axis, axis)) > 1e-6) return Error{where + ": axes must be orthogonal"};
    axes.push_back({axis, radians(lo), radians(hi)});
  }
  return JointLimits::dofs(axes);
}

nlohmann::ordered_json limitsToJson(const JointLimits& limits) {
  if (limits.isFree()) return "free";
  if (limits.dofCount() == 0) return "fixed";
  nlohmann::ordered_json axes = nlohmann::ordered_json::array();
  for (const DofAxis& a : limits.axes())
    axes.push_back({{"axis", {a.axis.x, a.axis.y, a.axis.z}}, {"min", degrees(a.min)}, {"max", degrees(a.max)}});
  return axes;
}

Result<JointLimits> limitsFromExtras(const Document& doc, int node) {
  const auto& nodes = doc.json.value("nodes", nlohmann::ordered_json::array());
  if (!nodes.is_array() || static_cast<size_t>(node) >= nodes.size()) return JointLimits::free();
  const auto& n = nodes[static_cast<size_t>(node)];
  if (!n.is_object() || !n.contains("extras") || !n["extras"].is_object()) return JointLimits::free();
  const auto& extras = n["extras"];
  if (!extras.contains("untangle") || !extras["untangle"].is_object() || !extras["untangle"].contains("joint"))
    return JointLimits::free();
  return limitsFromJson(extras["untangle"]["joint"], doc.file + ": " + object("nodes", node) + ".extras.untangle.joint");
}

Status applyLimitsFile(const std::filesystem::path& file, Character& character) {
  auto bytes = readFile(file);
  if (!bytes) return bytes.error();
  const auto j = nlohmann::ordered_json::parse(bytes->begin(), bytes->end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Error{file.string() + ": JSON: expected an object of joint name: limits"};
  for (const auto& [name, value] : j.items()) {
    const int node = character.skeleton.find(name);
    if (node < 0) return Error{file.string() + ": " + name + ": no joint of that name"};
    auto limits = limitsFromJson(value, file.string() + ": " + name);
    if (!limits) return limits.error();
    character.limits[static_cast<size_t>(node)] = *limits;
  }
  return Ok{};
}

}  // namespace untangle::io
