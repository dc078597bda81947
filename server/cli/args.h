#pragma once
// A small strict flag parser: `--name value` and `--switch`; unknown flags, missing
// values and stray words are errors naming them.
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace glint::cli {

class Args {
 public:
  // `valued`: flags that take a value; `switches`: flags that do not; `positional`:
  // how many bare words are accepted.
  Args(const std::vector<std::string>& argv, const std::set<std::string>& valued,
       const std::set<std::string>& switches, int positional = 0);

  bool Has(const std::string& flag) const;
  std::string Get(const std::string& flag) const;  // InputError when absent
  std::string Get(const std::string& flag, const std::string& fallback) const;
  int GetInt(const std::string& flag, int fallback) const;
  double GetDouble(const std::string& flag, double fallback) const;
  const std::vector<std::string>& Positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> switches_;
  std::vector<std::string> positional_;
};

}  // namespace glint::cli
