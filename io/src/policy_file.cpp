#include "untangle/io/policy_file.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "document.h"
#include "untangle/io/files.h"

namespace untangle::io {
namespace {

using json = nlohmann::json;

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

std::string reasonList() {
  std::string s;
  for (std::string_view r : kPolicyReasons) s += (s.empty() ? "" : ", ") + std::string(r);
  return s;
}

}  // namespace

std::string policyJson(const PolicyFile& p) {
  std::string s = "{\n";
  auto field = [&](const char* key, const json& value) { s += "  " + dump(json(key)) + ": " + dump(value) + ",\n"; };
  field("untangle_policy", 1);
  field("file", p.file);
  field("samples", p.samples);
  field("seed", p.seed);
  field("amplitude", p.amplitude);
  field("threshold", p.threshold);
  field("clips", p.clips);
  field("key_poses", p.keyPoses);
  field("checked_by_default", p.checkedByDefault);
  s += "  \"disabled\": [";
  for (size_t i = 0; i < p.disabled.size(); ++i) {
    const PolicyFileEntry& e = p.disabled[i];
    // One pair per line, keys in schema order (json objects would sort them).
    s += std::string(i ? "," : "") + "\n    {\"a\": " + dump(e.a) + ", \"b\": " + dump(e.b) + ", \"reason\": " + dump(e.reason) +
         ", \"fraction\": " + (e.fraction < 0.0 ? std::string("null") : dump(e.fraction)) + ", \"samples\": " + dump(e.samples) + "}";
  }
  s += p.disabled.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return s;
}

Result<PolicyFile> parsePolicyJson(std::string_view text, const std::string& name) {
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) return Error{name + ": the file is empty (expected an untangle policy file)"};
  if (const std::string fault = jsonShapeFault(text); !fault.empty()) return Error{name + ": JSON: " + fault};
  const json j = json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) return Error{name + ": not valid JSON"};
  if (!j.is_object()) return Error{name + ": expected a JSON object (an untangle policy file)"};
  const auto version = j.find("untangle_policy");
  if (version == j.end()) return Error{name + ": not an untangle policy file (no \"untangle_policy\": 1)"};
  if (!version->is_number_integer() || *version != 1)
    return Error{name + ": untangle_policy: version " + excerpt(dump(*version)) + " is not supported (expected 1)"};

  PolicyFile p;
  auto integer = [&](const char* key, long long& out) -> Status {
    const auto it = j.find(key);
    if (it == j.end()) return Ok{};
    if (!it->is_number_integer() || (it->is_number_unsigned() && it->get<uint64_t>() > static_cast<uint64_t>(INT64_MAX)) || it->get<long long>() < 0)
      return Error{name + ": " + key + ": expected a non-negative integer, not " + excerpt(dump(*it))};
    out = it->get<long long>();
    return Ok{};
  };
  auto number = [&](const char* key, double& out) -> Status {
    const auto it = j.find(key);
    if (it == j.end()) return Ok{};
    if (!it->is_number()) return Error{name + ": " + key + ": expected a number, not " + excerpt(dump(*it))};
    out = it->get<double>();
    return Ok{};
  };
  if (const auto it = j.find("file"); it != j.end()) {
    if (!it->is_string()) return Error{name + ": file: expected a string, not " + excerpt(dump(*it))};
    p.file = it->get<std::string>();
  }
  for (auto s : {integer("samples", p.samples), integer("key_poses", p.keyPoses), integer("checked_by_default", p.checkedByDefault),
                 number("amplitude", p.amplitude), number("threshold", p.threshold)})
    if (!s) return s.error();
  if (const auto it = j.find("seed"); it != j.end()) {
    if (!it->is_number_unsigned()) return Error{name + ": seed: expected a non-negative integer, not " + excerpt(dump(*it))};
    p.seed = it->get<uint64_t>();
  }
  if (const auto it = j.find("clips"); it != j.end()) {
    if (!it->is_boolean()) return Error{name + ": clips: expected true or false, not " + excerpt(dump(*it))};
    p.clips = it->get<bool>();
  }

  const auto disabled = j.find("disabled");
  if (disabled == j.end()) return Error{name + ": no \"disabled\" list"};
  if (!disabled->is_array()) return Error{name + ": disabled: expected a list of pairs"};
  for (size_t i = 0; i < disabled->size(); ++i) {
    const json& e = (*disabled)[i];
    const std::string where = name + ": disabled[" + std::to_string(i) + "]";
    if (!e.is_object()) return Error{where + ": expected an object {\"a\": LIMB, \"b\": LIMB, \"reason\": ...}"};
    PolicyFileEntry entry;
    for (auto [key, out] : {std::pair{"a", &entry.a}, std::pair{"b", &entry.b}, std::pair{"reason", &entry.reason}}) {
      const auto it = e.find(key);
      if (it == e.end()) return Error{where + ": no \"" + key + "\""};
      if (!it->is_string()) return Error{where + ": " + key + ": expected a string, not " + excerpt(dump(*it))};
      *out = it->get<std::string>();
    }
    if (std::find(std::begin(kPolicyReasons), std::end(kPolicyReasons), entry.reason) == std::end(kPolicyReasons))
      return Error{where + ": reason " + quote(entry.reason) + " is not one of " + reasonList()};
    if (const auto it = e.find("fraction"); it != e.end() && !it->is_null()) {
      if (!it->is_number() || !(it->get<double>() >= 0.0 && it->get<double>() <= 1.0))
        return Error{where + ": fraction: expected a number from 0 to 1 or null, not " + excerpt(dump(*it))};
      entry.fraction = it->get<double>();
    }
    if (const auto it = e.find("samples"); it != e.end()) {
      if (!it->is_number_integer() || (it->is_number_unsigned() && it->get<uint64_t>() > static_cast<uint64_t>(INT64_MAX)) ||
          it->get<long long>() < 0)
        return Error{where + ": samples: expected a non-negative integer, not " + excerpt(dump(*it))};
      entry.samples = it->get<long long>();
    }
    p.disabled.push_back(std::move(entry));
  }
  return p;
}

Result<PolicyFile> readPolicyFile(const std::filesystem::path& path) {
  auto bytes = readFile(path);
  if (!bytes) return bytes.error();
  return parsePolicyJson({reinterpret_cast<const char*>(bytes->data()), bytes->size()}, path.string());
}

}  // namespace untangle::io
