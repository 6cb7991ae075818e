// Explicit registration of every built-in plugin listed in plugins.def.
#include <mutex>

#include "pdlab/registry.hpp"

namespace pdlab {
#define PDLAB_PLUGIN(fn) void fn();
#include "plugins.def"
#undef PDLAB_PLUGIN

void register_builtin_plugins() {
  static std::once_flag once;
  std::call_once(once, [] {
#define PDLAB_PLUGIN(fn) fn();
#include "plugins.def"
#undef PDLAB_PLUGIN
  });
}
}  // namespace pdlab
