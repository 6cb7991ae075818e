// Gradient laws and bond rules written in Python (pdlab.gradient_law, pdlab.bond_rule): C++
// plugins in the same registries as the built-in ones, each call of which calls the Python
// function with the GIL taken. Plugins are called at set-up only (plugins.hpp), so the step
// loop never enters Python. Decorating a name again replaces the function (a notebook cell run
// twice), as long as its parameters stay the same.
#include <map>
#include <memory>

#include <fmt/core.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "pdlab/plugins.hpp"

namespace pdlab::py {
namespace {

// A Python object that C++ may drop without the GIL, or after the interpreter has finished
// (the registries live until the process exits).
class PyRef {
public:
  explicit PyRef(pyb::object o) : p_(o.release().ptr()) {}
  PyRef(const PyRef&) = delete;
  PyRef& operator=(const PyRef&) = delete;
  ~PyRef() {
    if (!p_ || !Py_IsInitialized()) return;
    pyb::gil_scoped_acquire gil;
    Py_DECREF(p_);
  }
  pyb::handle get() const { return p_; }

private:
  PyObject* p_;
};

struct PyPlugin {
  std::string family, name;
  std::vector<ParamSpec> params;
  bool midpoint = false;
  std::shared_ptr<PyRef> fn;  // replaced under the GIL; read under it
};

std::map<std::string, std::shared_ptr<PyPlugin>>& py_plugins() {
  static auto* m = new std::map<std::string, std::shared_ptr<PyPlugin>>;  // never freed: see PyRef
  return *m;
}

// The call's state: the function as it was when the plugin was made, and its parameters as
// keyword arguments. Made and called without the GIL held by the caller.
struct Call {
  std::shared_ptr<PyRef> fn, kwargs;
  std::string what;  // "gradient law 'name'", for messages

  Call(const PyPlugin& p, const ParamValues& pv) : what(fmt::format("{} '{}'", p.family == "gradient" ? "gradient law" : "bond rule", p.name)) {
    pyb::gil_scoped_acquire gil;
    fn = p.fn;
    pyb::dict kw;
    for (const auto& s : p.params) {
      const char* k = s.name.c_str();
      switch (s.kind) {
        case ParamSpec::Kind::Real: kw[k] = pv.real(s.name); break;
        case ParamSpec::Kind::Integer: kw[k] = pv.integer(s.name); break;
        case ParamSpec::Kind::Bool: kw[k] = pv.boolean(s.name); break;
        case ParamSpec::Kind::String: kw[k] = pv.string(s.name); break;
        case ParamSpec::Kind::Reals: kw[k] = pyb::cast(pv.reals(s.name)); break;
        case ParamSpec::Kind::Pairs: kw[k] = pyb::cast(pv.pairs(s.name)); break;
        case ParamSpec::Kind::Strings: kw[k] = pyb::cast(pv.string_list(s.name)); break;
      }
    }
    kwargs = std::make_shared<PyRef>(std::move(kw));
  }

  template <class... A>
  pyb::object operator()(A&&... a) const {
    return pyb::reinterpret_borrow<pyb::object>(fn->get())(std::forward<A>(a)...,
                                                            **pyb::reinterpret_borrow<pyb::dict>(kwargs->get()));
  }

  double number(const pyb::handle& r, const char* role) const {
    PyObject* f = PyNumber_Float(r.ptr());
    if (!f) {
      PyErr_Clear();
      throw pyb::type_error(fmt::format("{} returned {} for {}; expected a number", what,
                                        pyb::repr(r).cast<std::string>(), role));
    }
    const double v = PyFloat_AS_DOUBLE(f);
    Py_DECREF(f);
    return v;
  }
};

class PyGradientLaw final : public GradientLaw {
public:
  PyGradientLaw(const PyPlugin& p, const ParamValues& pv) : call_(p, pv) {}
  double value(double at_from, double at_to, double t) const override {
    pyb::gil_scoped_acquire gil;
    return call_.number(call_(at_from, at_to, t), "value(at_from, at_to, t)");
  }

private:
  Call call_;
};

class PyBondRule final : public BondRule {
public:
  PyBondRule(const PyPlugin& p, const ParamValues& pv) : call_(p, pv), midpoint_(p.midpoint) {}
  BondProps combine(const MaterialProps& a, const MaterialProps& b, const MaterialProps& mid) const override {
    pyb::gil_scoped_acquire gil;
    const pyb::object r = midpoint_ ? call_(a, b, mid) : call_(a, b);
    if (!pyb::isinstance<pyb::sequence>(r) || pyb::len(r) != 2)
      throw pyb::type_error(fmt::format("{} returned {}; expected a pair (E, G0)", call_.what,
                                        pyb::repr(r).cast<std::string>()));
    const pyb::sequence s = r;
    return {call_.number(s[0], "E"), call_.number(s[1], "G0")};
  }
  bool needs_midpoint() const override { return midpoint_; }

private:
  Call call_;
  bool midpoint_;
};

bool same_params(const std::vector<ParamSpec>& a, const std::vector<ParamSpec>& b) {
  if (a.size() != b.size()) return false;
  for (size_t k = 0; k < a.size(); ++k)
    if (a[k].name != b[k].name || a[k].kind != b[k].kind || a[k].default_value != b[k].default_value ||
        a[k].min != b[k].min || a[k].max != b[k].max || a[k].min_exclusive != b[k].min_exclusive ||
        a[k].choices != b[k].choices)
      return false;
  return true;
}

template <class Base, class Impl>
void add_to_registry(const std::shared_ptr<PyPlugin>& p, const std::string& summary, const std::string& citation) {
  Registry<Base>::instance().add(
      {p->name, summary, citation, p->params, [p](const ParamValues& pv) -> std::unique_ptr<Base> { return std::make_unique<Impl>(*p, pv); }});
}

// family: "gradient" or "bond". Returns true when it replaced an earlier Python function.
bool register_python_plugin(const std::string& family, const std::string& name, const pyb::function& fn,
                            const std::vector<ParamSpec>& params, bool midpoint, const std::string& summary,
                            const std::string& citation) {
  const std::string key = family + "/" + name;
  auto& plugs = py_plugins();
  if (auto it = plugs.find(key); it != plugs.end()) {
    PyPlugin& old = *it->second;
    if (!same_params(old.params, params) || old.midpoint != midpoint)
      throw pyb::value_error(fmt::format("the {} plugin '{}' is registered already with other parameters (or midpoint); "
                                         "a new interpreter can register it anew", family, name));
    old.fn = std::make_shared<PyRef>(fn);
    return true;
  }
  const bool taken = family == "gradient" ? Registry<GradientLaw>::instance().contains(name)
                                          : Registry<BondRule>::instance().contains(name);
  if (taken) throw pyb::value_error(fmt::format("a {} plugin named '{}' exists already (built in or loaded)", family, name));
  auto p = std::make_shared<PyPlugin>(PyPlugin{family, name, params, midpoint, std::make_shared<PyRef>(fn)});
  if (family == "gradient") add_to_registry<GradientLaw, PyGradientLaw>(p, summary, citation);
  else add_to_registry<BondRule, PyBondRule>(p, summary, citation);
  plugs[key] = p;
  return false;
}

}  // namespace

void bind_plugins(pyb::module_& m) {
  pyb::enum_<ParamSpec::Kind>(m, "ParamKind")
      .value("real", ParamSpec::Kind::Real)
      .value("integer", ParamSpec::Kind::Integer)
      .value("bool", ParamSpec::Kind::Bool)
      .value("string", ParamSpec::Kind::String);
  pyb::class_<ParamSpec>(m, "ParamSpec")
      .def(pyb::init<>())
      .def_readwrite("name", &ParamSpec::name)
      .def_readwrite("kind", &ParamSpec::kind)
      .def_readwrite("default", &ParamSpec::default_value)
      .def_readwrite("unit", &ParamSpec::unit)
      .def_readwrite("doc", &ParamSpec::doc)
      .def_readwrite("min", &ParamSpec::min)
      .def_readwrite("max", &ParamSpec::max)
      .def_readwrite("choices", &ParamSpec::choices)
      .def_readwrite("min_exclusive", &ParamSpec::min_exclusive);
  pyb::class_<MaterialProps>(m, "MaterialProps", "a point's material: E [Pa], rho [kg/m^3], G0 [J/m^2]")
      .def(pyb::init<double, double, double>(), pyb::arg("E"), pyb::arg("rho"), pyb::arg("G0"))
      .def_readonly("E", &MaterialProps::E)
      .def_readonly("rho", &MaterialProps::rho)
      .def_readonly("G0", &MaterialProps::G0)
      .def("__repr__", [](const MaterialProps& p) { return fmt::format("MaterialProps(E={}, rho={}, G0={})", p.E, p.rho, p.G0); });
  m.def("register_python_plugin", &register_python_plugin, pyb::arg("family"), pyb::arg("name"), pyb::arg("fn"),
        pyb::arg("params"), pyb::arg("midpoint"), pyb::arg("summary"), pyb::arg("citation"));
}

}  // namespace pdlab::py
