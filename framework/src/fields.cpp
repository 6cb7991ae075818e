// The output fields (fields.hpp): the framework's table, and a run's with its model's fields.
#include "pdlab/fields.hpp"

#include "pdlab/system.hpp"

namespace pdlab {

void vector3(const double* xy, size_t n, std::vector<double>& out) {
  out.resize(3 * n);
  for (size_t i = 0; i < n; ++i) {
    out[3 * i] = xy[2 * i];
    out[3 * i + 1] = xy[2 * i + 1];
    out[3 * i + 2] = 0.0;
  }
}

namespace {
void per_point(const std::vector<double>& v, std::vector<double>& out) { out = v; }
}  // namespace

const std::vector<FieldSpec>& field_table() {
  static const std::vector<FieldSpec> t = {
      {"damage", 1, "1", "1 - intact / all bond weight (beta V_j) of the point's family", false,
       [](System& S, std::vector<double>& out) { out = S.damage(); }},
      {"strain_energy_density", 1, "J/m^3", "strain energy density of the model at the point", true,
       [](System& S, std::vector<double>& out) { S.strain_energy_density(out); }},
      {"displacement", 3, "m", "displacement u (x, y, 0)", false,
       [](System& S, std::vector<double>& out) { vector3(S.u(), S.n(), out); }},
      {"velocity", 3, "m/s", "velocity v (x, y, 0)", false,
       [](System& S, std::vector<double>& out) { vector3(S.v(), S.n(), out); }},
      {"E", 1, "Pa", "Young's modulus of the point (gradient law)", false,
       [](System& S, std::vector<double>& out) { per_point(S.points().E, out); }},
      {"rho", 1, "kg/m^3", "density of the point (gradient law)", false,
       [](System& S, std::vector<double>& out) { per_point(S.points().rho, out); }},
      {"G0", 1, "J/m^2", "fracture energy of the point (gradient law)", false,
       [](System& S, std::vector<double>& out) { per_point(S.points().G0, out); }},
  };
  return t;
}

const FieldSpec* find_field(const std::string& name) {
  for (const auto& f : field_table())
    if (name == f.name) return &f;
  return nullptr;
}

std::vector<std::string> field_names() {
  std::vector<std::string> out;
  for (const auto& f : field_table()) out.emplace_back(f.name);
  return out;
}

std::vector<FieldSpec> run_fields(const RightHandSide& model) {
  std::vector<FieldSpec> out = field_table();
  for (const auto& f : model.point_fields())
    out.push_back({f.name, 1, f.unit, f.doc, false, [name = f.name](System& S, std::vector<double>& v) {
                     v.assign(S.n(), 0.0);
                     S.model().rhs().point_field(name, S.u(), v);
                   }});
  return out;
}

}  // namespace pdlab
