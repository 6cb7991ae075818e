// A test plugin of this pdlab version but an older plugin interface: it writes the entry points
// by hand, as PDLAB_PLUGIN_ENTRY does but with an older interface number, returning
// "pdlab <this version> plugin-abi 0". The loader must refuse it (exit 2, one line naming the
// file) without calling its registration function. Used by tests/test_plugins.cpp.
#include <cstdlib>

#include <pdlab/plugin_api.hpp>

PDLAB_PLUGIN_EXPORT const char* pdlab_plugin_abi() { return "pdlab " PDLAB_VERSION " plugin-abi 0"; }
PDLAB_PLUGIN_EXPORT void pdlab_plugin_register() { std::abort(); }  // never reached: refused first
