#include "limits_extras.h"

#include "untangle/core/text.h"
#include "untangle/io/gltf.h"

#include <cmath>
#include <cstdio>
#include <string_view>
#include <unordered_map>

namespace untangle::io {

Result<JointLimits> limitsFromJson(const nlohmann::ordered_json& j, const std::string& where) {
  if (j.is_string() && j == "free") return JointLimits::free();
  if (j.is_string() && j == "fixed") return JointLimits::fixed();
  if (!j.is_array() || j.empty() || j.size() > 3)
    return Error{where + ": expected \"free\", \"fixed\" or a list of 1 to 3 axes"};
  std::vector<DofAxis> axes;
  std::vector<Vec3> given;  // as written, for the orthogonality check
  for (const auto& a : j) {
    const std::string axisName = "axis " + std::to_string(axes.size());
    if (!a.is_object() || !a.contains("axis") || !a["axis"].is_array() || a["axis"].size() != 3 ||
        !a.value("min", nlohmann::ordered_json()).is_number() || !a.value("max", nlohmann::ordered_json()).is_number())
      return Error{where + ": each axis needs \"axis\": [x, y, z], \"min\" and \"max\" in degrees"};
    Vec3 axis(0.0);
    for (int c = 0; c < 3; ++c) {
      if (!a["axis"][static_cast<size_t>(c)].is_number()) return Error{where + ": axis components must be numbers"};
      axis[c] = a["axis"][static_cast<size_t>(c)].get<double>();
    }
    const double lo = a["min"].get<double>(), hi = a["max"].get<double>();
    if (!std::isfinite(axis.x) || !std::isfinite(axis.y) || !std::isfinite(axis.z))
      return Error{where + ": " + axisName + " is not finite"};
    if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi || lo < -180 || hi > 180)
      return Error{where + ": " + axisName + ": needs -180 <= min <= max <= 180"};
    // One tolerance with core (kAxisTolerance): unit length and orthogonal within it, then made
    // exactly orthonormal (Gram-Schmidt) so that JointLimits::dofs' checks hold.
    const double length = glm::length(axis);
    if (!(std::abs(length - 1.0) <= kAxisTolerance))
      return Error{where + ": " + axisName + " has length " + formatNumber(length, 9) + ", not 1 within " + formatNumber(kAxisTolerance, 9)};
    for (size_t k = 0; k < given.size(); ++k)
      if (const double d = glm::dot(given[k], axis); !(std::abs(d) <= kAxisTolerance))
        return Error{where + ": axes " + std::to_string(k) + " and " + std::to_string(given.size()) +
                     " are not orthogonal (dot product " + formatNumber(d, 9) + ", tolerance " + formatNumber(kAxisTolerance, 9) + ")"};
    given.push_back(axis);
    Vec3 exact = axis;
    for (const DofAxis& other : axes) exact -= glm::dot(exact, other.axis) * other.axis;
    axes.push_back({glm::normalize(exact), radians(lo), radians(hi)});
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
  // By reference: json.value("nodes", …) would copy the whole array for every node.
  const auto it = doc.json.find("nodes");
  if (it == doc.json.end() || !it->is_array() || node < 0 || static_cast<size_t>(node) >= it->size()) return JointLimits::free();
  const auto& n = (*it)[static_cast<size_t>(node)];
  if (!n.is_object() || !n.contains("extras") || !n["extras"].is_object()) return JointLimits::free();
  const auto& extras = n["extras"];
  if (!extras.contains("untangle") || !extras["untangle"].is_object() || !extras["untangle"].contains("joint"))
    return JointLimits::free();
  return limitsFromJson(extras["untangle"]["joint"], doc.file + ": " + object("nodes", node) + ".extras.untangle.joint");
}

Status applyLimitsFile(const std::filesystem::path& file, Character& character) {
  auto bytes = readFile(file);
  if (!bytes) return bytes.error();
  if (const std::string fault = jsonShapeFault({reinterpret_cast<const char*>(bytes->data()), bytes->size()}); !fault.empty())
    return Error{file.string() + ": JSON: " + fault};
  nlohmann::ordered_json j;
  try {
    j = nlohmann::ordered_json::parse(bytes->begin(), bytes->end());
  } catch (const nlohmann::json::exception& e) {  // NaN, 1e400, bad UTF-8, a missing brace
    const auto* parse = dynamic_cast<const nlohmann::json::parse_error*>(&e);
    return Error{file.string() + ": JSON: " + (parse ? "not valid JSON at byte " + std::to_string(parse->byte) + " (numbers must be finite, text UTF-8)"
                                                    : std::string("a number does not fit a double"))};
  }
  if (!j.is_object()) return Error{file.string() + ": JSON: expected an object of joint name: limits"};
  // A key names a joint as a report does (Character::jointNames), or as `name#index` for the node
  // of that index in the file (`#index` when it has no name), or by a plain name: the first node
  // of that name. A key two nodes answer to, or two keys for one node, are refused: a limit on
  // the wrong joint would pass silently.
  const std::vector<std::string> reported = character.jointNames();
  std::unordered_map<std::string, int> byName;  // −2: ambiguous
  auto add = [&](const std::string& key, int node) {
    auto [it, fresh] = byName.emplace(key, node);
    if (!fresh && it->second != node) it->second = -2;
  };
  for (int i = 0; i < character.skeleton.nodeCount(); ++i) {
    add(reported[static_cast<size_t>(i)], i);
    add(character.skeleton.node(i).name + "#" + std::to_string(character.fileIndex(i)), i);
  }
  for (int i = 0; i < character.skeleton.nodeCount(); ++i)  // a plain name a report does not use: its first node
    if (!character.skeleton.node(i).name.empty()) byName.try_emplace(character.skeleton.node(i).name, i);
  std::unordered_map<int, std::string> keyOf;  // node → the key that set it
  for (const auto& [name, value] : j.items()) {
    const auto found = byName.find(name);
    const int node = found == byName.end() ? -1 : found->second;
    if (node == -2) return Error{file.string() + ": " + quote(name) + ": names two joints; use name#index (the node's index in the file)"};
    if (node < 0) return Error{file.string() + ": " + quote(name) + ": no joint of that name (a node's name, or name#index with the node's index in the file)"};
    if (const auto [it, fresh] = keyOf.emplace(node, name); !fresh)
      return Error{file.string() + ": " + quote(it->second) + " and " + quote(name) + " name the same joint"};
    auto limits = limitsFromJson(value, file.string() + ": " + quote(name));
    if (!limits) return limits.error();
    character.limits[static_cast<size_t>(node)] = *limits;
  }
  return Ok{};
}

}  // namespace untangle::io
