#pragma once
#include <string>

namespace glint {

// The shared real-data folder: $GLINT_SHARED_DATA_DIR when set, else the build's
// default (../shared/data beside the checkout).
std::string SharedDataDir();

}  // namespace glint
