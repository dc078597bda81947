#pragma once
// Strict JSON reading: every object's keys are checked against what the reader
// consumed, so a misspelt key is an error naming its path ("scene.effects.noise"),
// never silently ignored.
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/util/error.h"

namespace glint::proto {

using Json = nlohmann::json;

// An InputError with a stable machine-readable code, so the daemon can answer
// {"error": {"code": "unknown_key", ...}}: "malformed_json" (ParseJson), "unknown_key"
// (ObjectReader::Finish), or a code the caller names.
class CodedInputError : public InputError {
 public:
  CodedInputError(std::string code, const std::string& message) : InputError(message), code_(std::move(code)) {}
  const std::string& code() const { return code_; }

 private:
  std::string code_;
};

// Parses text (CodedInputError "malformed_json" naming `what` and the parser's position on failure).
Json ParseJson(const std::string& text, const std::string& what);
Json ReadJsonFile(const std::string& path);
// Writes with a trailing newline via a temporary file and rename.
void WriteJsonFile(const std::string& path, const Json& j);

class ObjectReader {
 public:
  // Throws InputError when `j` is not an object.
  ObjectReader(const Json& j, std::string path);
  // Throws CodedInputError("unknown_key") listing the keys nobody read.
  void Finish() const;

  bool Has(const std::string& key) const;
  const Json& Raw(const std::string& key);  // marks it read; InputError when absent
  std::string Path(const std::string& key) const { return path_ + "." + key; }

  double Number(const std::string& key);
  double Number(const std::string& key, double fallback);
  int Int(const std::string& key);
  int Int(const std::string& key, int fallback);
  bool Bool(const std::string& key, bool fallback);
  std::string String(const std::string& key);
  std::string String(const std::string& key, const std::string& fallback);
  Eigen::Vector3d Vec3(const std::string& key);
  Eigen::Vector3d Vec3(const std::string& key, const Eigen::Vector3d& fallback);
  std::vector<double> Numbers(const std::string& key);

 private:
  const Json& j_;
  std::string path_;
  mutable std::set<std::string> read_;
};

double AsNumber(const Json& j, const std::string& path);
Eigen::Vector3d AsVec3(const Json& j, const std::string& path);

}  // namespace glint::proto
