#include "proto/strict_json.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/util/error.h"

namespace glint::proto {

Json ParseJson(const std::string& text, const std::string& what) {
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {  // parse_error, and out_of_range for numbers like 1e999
    throw CodedInputError("malformed_json", what + ": malformed JSON: " + e.what());
  }
}

Json ReadJsonFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  GLINT_CHECK_INPUT(in, path << ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseJson(ss.str(), path);
}

void WriteJsonFile(const std::string& path, const Json& j) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    GLINT_CHECK_INPUT(out, path << ": cannot write");
    out << j.dump(2) << "\n";
    GLINT_CHECK_INPUT(out.good(), path << ": write failed");
  }
  std::filesystem::rename(tmp, path);
}

ObjectReader::ObjectReader(const Json& j, std::string path) : j_(j), path_(std::move(path)) {
  GLINT_CHECK_INPUT(j.is_object(), path_ << ": expected a JSON object");
}

void ObjectReader::Finish() const {
  std::string unknown;
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (!read_.count(it.key())) unknown += (unknown.empty() ? "" : ", ") + Path(it.key());
  }
  if (!unknown.empty()) throw CodedInputError("unknown_key", "unknown key(s): " + unknown);
}

bool ObjectReader::Has(const std::string& key) const { return j_.contains(key); }

const Json& ObjectReader::Raw(const std::string& key) {
  GLINT_CHECK_INPUT(j_.contains(key), Path(key) << ": required key is missing");
  read_.insert(key);
  return j_.at(key);
}

double AsNumber(const Json& j, const std::string& path) {
  GLINT_CHECK_INPUT(j.is_number(), path << ": expected a number");
  const double v = j.get<double>();
  GLINT_CHECK_INPUT(std::isfinite(v), path << ": must be finite");
  return v;
}

Eigen::Vector3d AsVec3(const Json& j, const std::string& path) {
  GLINT_CHECK_INPUT(j.is_array() && j.size() == 3, path << ": expected an array of 3 numbers");
  return Eigen::Vector3d(AsNumber(j[0], path + "[0]"), AsNumber(j[1], path + "[1]"), AsNumber(j[2], path + "[2]"));
}

double ObjectReader::Number(const std::string& key) { return AsNumber(Raw(key), Path(key)); }
double ObjectReader::Number(const std::string& key, double fallback) { return Has(key) ? Number(key) : fallback; }

int ObjectReader::Int(const std::string& key) {
  const Json& v = Raw(key);
  GLINT_CHECK_INPUT(v.is_number_integer(), Path(key) << ": expected an integer");
  // get<int>() would wrap silently (4294967297 -> 1).
  const bool in_range = v.is_number_unsigned()
                            ? v.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<int>::max())
                            : v.get<int64_t>() >= std::numeric_limits<int>::min() &&
                                  v.get<int64_t>() <= std::numeric_limits<int>::max();
  GLINT_CHECK_INPUT(in_range, Path(key) << ": integer out of range");
  return v.get<int>();
}
int ObjectReader::Int(const std::string& key, int fallback) { return Has(key) ? Int(key) : fallback; }

bool ObjectReader::Bool(const std::string& key, bool fallback) {
  if (!Has(key)) return fallback;
  const Json& v = Raw(key);
  GLINT_CHECK_INPUT(v.is_boolean(), Path(key) << ": expected true or false");
  return v.get<bool>();
}

std::string ObjectReader::String(const std::string& key) {
  const Json& v = Raw(key);
  GLINT_CHECK_INPUT(v.is_string(), Path(key) << ": expected a string");
  return v.get<std::string>();
}
std::string ObjectReader::String(const std::string& key, const std::string& fallback) {
  return Has(key) ? String(key) : fallback;
}

Eigen::Vector3d ObjectReader::Vec3(const std::string& key) { return AsVec3(Raw(key), Path(key)); }
Eigen::Vector3d ObjectReader::Vec3(const std::string& key, const Eigen::Vector3d& fallback) {
  return Has(key) ? Vec3(key) : fallback;
}

std::vector<double> ObjectReader::Numbers(const std::string& key) {
  const Json& v = Raw(key);
  GLINT_CHECK_INPUT(v.is_array(), Path(key) << ": expected an array of numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(AsNumber(v[i], Path(key) + "[" + std::to_string(i) + "]"));
  return out;
}

}  // namespace glint::proto
