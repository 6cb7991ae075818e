// A test plugin that registers a bond rule under a name pdlab already has ("average"). The
// registry refuses a second entry of the same name, and the loader reports it as an input error
// naming this file (exit 2). Used by tests/test_plugins.cpp.
#include <memory>

#include <pdlab/plugin_api.hpp>
#include <pdlab/plugins.hpp>

namespace {
class NotAverage final : public pdlab::BondRule {
public:
  pdlab::BondProps combine(const pdlab::MaterialProps& a, const pdlab::MaterialProps&,
                           const pdlab::MaterialProps&) const override {
    return {a.E, a.G0};
  }
};

void register_duplicate() {
  pdlab::Registry<pdlab::BondRule>::instance().add(
      {"average", "a second rule named like the built-in one (must be refused)", "tests/plugins/duplicate.cpp", {},
       [](const pdlab::ParamValues&) { return std::make_unique<NotAverage>(); }});
}
}  // namespace

PDLAB_PLUGIN_ENTRY(register_duplicate)
