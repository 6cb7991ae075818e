// Plugins from outside the tree: shared libraries loaded with dlopen before the experiment file
// is read (`pdlab run --plugin lib.so`, or PDLAB_PLUGIN_PATH). Each exports the entry points of
// plugin_api.hpp; its names then sit in the same registries as the built-in plugins, because it
// links the same libpdlab.so (registry.hpp). docs/plugins.md walks through writing one.
#pragma once
#include <string>
#include <vector>

namespace pdlab {

struct LoadedPlugin {
  std::string path;                 // absolute, symlinks resolved
  std::string abi;                  // what its pdlab_plugin_abi() returned
  std::vector<std::string> names;   // what it registered, as "family/name"
};

// This pdlab's version and plugin ABI (PDLAB_PLUGIN_ABI_STRING as compiled into libpdlab.so).
const char* plugin_abi();

// Load one plugin library: check that it exists, dlopen it, compare its ABI string with ours and
// call its registration function. A file already loaded is not loaded again. Every refusal is an
// InputError naming the file (one line; the CLI exits with 2): the file is missing, is not a
// shared library, is a shared library without pdlab's entry points, was built against another
// pdlab, or registers a name that is taken. `origin` says where the path came from, for the message.
void load_plugin(const std::string& path, const std::string& origin = "--plugin");

// The files a PDLAB_PLUGIN_PATH-style list names: entries separated by ':', each a plugin file or
// a directory whose *.so files are all taken (in name order). Empty entries are skipped; a
// missing file is reported by load_plugin.
std::vector<std::string> plugin_path_files(const std::string& list, const std::string& origin);

// Load the plugins of PDLAB_PLUGIN_PATH, then `files` (--plugin; files or directories). Afterwards
// PDLAB_PLUGIN_PATH lists every loaded file, so that the pdlab processes this one starts (study
// variants, validate, reproduce) load the same plugins.
void load_plugins(const std::vector<std::string>& files);

// Every plugin library loaded so far, in load order.
const std::vector<LoadedPlugin>& loaded_plugins();

}  // namespace pdlab
