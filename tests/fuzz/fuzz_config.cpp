// libFuzzer target for the experiment loader (load_experiment_text: TOML parse, overrides-free
// checks of every section, key, type and range). Any input must give a config or an InputError:
// another exception, a crash, a sanitizer report, a leak or a hang is a bug. Built only with
// -DPDLAB_BUILD_FUZZ=ON and clang (tests/fuzz/CMakeLists.txt); run by .ci/run for about a minute:
//   build-fuzz/tests/fuzz/fuzz_config -max_total_time=60 -timeout=10 CORPUS tests/fuzz/corpus
// Crashing inputs go to tests/fuzz/regressions/, which test_robustness loads on every ctest.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/registry.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pdlab::register_builtin_plugins();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)pdlab::load_experiment_text(text, "fuzz.toml");
  } catch (const pdlab::InputError&) {
  }
  return 0;
}
