// libFuzzer target for the experiment loader (load_experiment_text: TOML parse, --set overrides,
// checks of every section, key, type and range). Leading lines "#set key=value" (TOML comments,
// so the file still parses) become --set overrides, so apply_override is fuzzed too. Any input must give a config or an InputError:
// another exception, a crash, a sanitizer report, a leak or a hang is a bug. Built only with
// -DPDLAB_BUILD_FUZZ=ON and clang (tests/fuzz/CMakeLists.txt); run by .ci/run for about a minute:
//   build-fuzz/tests/fuzz/fuzz_config -max_total_time=60 -timeout=10 CORPUS tests/fuzz/corpus
// Crashing inputs go to tests/fuzz/regressions/, which test_robustness loads on every ctest.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/registry.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pdlab::register_builtin_plugins();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  for (size_t pos = 0; text.compare(pos, 5, "#set ") == 0;) {
    const size_t nl = text.find('\n', pos);
    overrides.push_back(text.substr(pos + 5, nl == std::string::npos ? std::string::npos : nl - pos - 5));
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  try {
    (void)pdlab::load_experiment_text(text, "fuzz.toml", overrides);
  } catch (const pdlab::InputError&) {
  }
  return 0;
}
