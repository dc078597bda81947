#include "core/util/data_dir.h"

#include <cstdlib>

#ifndef GLINT_DEFAULT_DATA_DIR
#define GLINT_DEFAULT_DATA_DIR "../shared/data"
#endif

namespace glint {

std::string SharedDataDir() {
  const char* env = std::getenv("GLINT_SHARED_DATA_DIR");
  return (env && *env) ? std::string(env) : std::string(GLINT_DEFAULT_DATA_DIR);
}

}  // namespace glint
