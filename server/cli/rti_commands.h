#pragma once
// `glint fit --rti ...` and `glint evaluate ...`: image-space fits of RTI captures.
#include <ostream>
#include <string>
#include <vector>

namespace glint::cli {

int RunFitRti(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);
int RunEvaluate(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace glint::cli
