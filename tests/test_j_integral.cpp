// The J-integral probe ([[probe]] kind = "j_integral", models/probe/j_integral.cpp) on states with
// known answers: the Williams / Irwin mode-I near-tip displacement field imposed on the points of
// a plate with a pre-crack (no time stepping: set u, sample the probe), for both force models,
// and the same field on a plate graded along the crack, where only the area term (Eischen 1987)
// keeps J independent of the radius. Then the probe's bad input and its invalid flag.
#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <numbers>

#include <fmt/core.h>

#include "pdlab/config.hpp"
#include "pdlab/error.hpp"
#include "pdlab/integrator.hpp"
#include "pdlab/observer.hpp"
#include "pdlab/system.hpp"
#include "k_field.hpp"

using namespace pdlab;

namespace {

// A 40 x 40 mm plate, dx = 0.25 mm (25600 points), horizon 4 dx (1 mm), an edge crack along y = 20 mm
// from the left edge to the centre. Probes centred on the tip with radii 8 and 15 mm: their disks
// (q = 1 within half the radius) span 8 and 15 horizons.
std::string plate(const std::string& material, const std::string& model) {
  return R"(
[experiment]
name = "j_probe"
[geometry]
length = 0.040
width = 0.040
thickness = 0.001
[discretization]
dx = 0.25e-3
m = 4
[material]
)" + material + R"(
[model]
fracture = false
)" + model + R"(
[[crack]]
from = [0.0, 0.020]
to = [0.020, 0.020]
[time]
end = 1.0e-6
dt = 1.0e-8
[[probe]]
name = "r8"
kind = "j_integral"
point = [0.020, 0.020]
radius = 0.008
[[probe]]
name = "r15"
kind = "j_integral"
crack = 0
radius = 0.015
)";
}

// Every probe of the file on the analytic field about the tip at (20, 20) mm (k_field.hpp).
std::map<std::string, test::KFieldJ> sample_k_field(const ExperimentConfig& cfg, double K, double E, double nu) {
  return test::sample_k_field(cfg, K, E, nu, {0.020, 0.020});
}

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

}  // namespace

// Reference: J = K^2 / E' (Irwin), E' = E in plane stress. The imposed field is at rest but is
// not a peridynamic equilibrium near the tip (the continuum's singular field on a nonlocal
// model), so the force density it leaves there is no acceleration: the check takes J's static
// terms, J - kinetic_terms (the inertia term rho u'' . du/de q with rho u'' that force density is
// what a run's state in motion or equilibrium feeds it). Tolerance 5%, set before the first run:
// the points within a horizon of the crack faces lack the bonds across the crack (the surface
// effect), an error of the order of the horizon over the radius (1 / 8 mm) on the part of the
// domain next to the faces, a few percent at most, plus the lattice's own stiffness (the bond-
// based model's W under a uniform strain on this lattice is 1.9% below the continuum's at m = 4,
// 4.3% at m = 3, where J's static terms came out 5.6% low: hence m = 4). Path independence: 5%
// between the two radii (the criterion for a homogeneous plate), for J's static terms and for J.
void check_homogeneous(const std::string& label, const std::string& model, double nu) {
  const double E = 3.0e9, K = 0.2e6;
  const ExperimentConfig cfg =
      load_experiment_text(plate("gradient = \"homogeneous\"\nE = 3.0e9\nrho = 1200.0\nG0 = 100.0", model), "j.toml");
  const auto v = sample_k_field(cfg, K, E, nu);
  REQUIRE(v.at("r8").valid);
  REQUIRE(v.at("r15").valid);
  const double ref = K * K / E, s8 = v.at("r8").J - v.at("r8").kinetic, s15 = v.at("r15").J - v.at("r15").kinetic;
  MESSAGE(label << ": static terms J(8 mm) = " << s8 << ", J(15 mm) = " << s15 << " J/m^2, K^2/E = " << ref
                << "; with the inertia term " << v.at("r8").J << ", " << v.at("r15").J);
  CHECK(rel(s8, ref) < 0.05);
  CHECK(rel(s15, ref) < 0.05);
  CHECK(rel(s15, s8) < 0.05);
  CHECK(rel(v.at("r15").J, v.at("r8").J) < 0.05);
  CHECK(std::abs(v.at("r8").area) < 1e-12 * ref);  // homogeneous: no area term
}

TEST_CASE("j_integral: the mode-I K-field on a bond-based plate gives J = K^2 / E, the same at two radii") {
  check_homogeneous("bond-based", "rhs = \"bond_based\"", 1.0 / 3.0);  // the bond-based 2D model's nu = 1/3
}

// The state-based model's nu is free: nu = 0.25 in plane stress, E' = E.
TEST_CASE("j_integral: the mode-I K-field on a state-based plate (nu = 0.25) gives J = K^2 / E") {
  check_homogeneous("state-based", "rhs = \"state_based\"\n[model.state_based]\nnu = 0.25", 0.25);
}

// A plate graded along the crack, E = E0 exp(x ln(10) / L) (tenfold over the plate), with the
// K-field displacement for E_tip = E(0.02 m). Its stress is E(x) / E_tip times the homogeneous
// one, not divergence-free: the force density it leaves is the inertia term's rho u''. With it
// and the area term -W (dE/dx / E) q, the domain integral's terms add up, in the continuum, to
// what the same displacement gives on a homogeneous plate of modulus E_tip, whatever the radius
// (docs/model.md, J-integral probe); without the area term J drifts by int q (dE/dx / E) W dA,
// which grows with the radius. Checked: with the term, J at the two radii within 10% of each
// other (the criterion for a graded strip) and of the homogeneous E_tip plate's J; without it the
// change between the radii is above 10% (the drift). The limit: the field is not a solution for a
// cracked graded plate, so this checks that the area term is the one the probe's other terms
// need, not a graded specimen's K against a published table.
TEST_CASE("j_integral: in a plate graded along the crack the area term keeps J path independent") {
  const double K = 0.2e6, E_tip = 1.0e9 * std::pow(10.0, 0.5);
  const auto v = sample_k_field(
      load_experiment_text(plate("gradient = \"exponential\"\naxis = \"x\"\nfrom = { E = 1.0e9, rho = 1200.0, G0 = 100.0 }\n"
                                 "to = { E = 10.0e9, rho = 1200.0, G0 = 100.0 }",
                                 "rhs = \"bond_based\""),
                           "j.toml"),
      K, E_tip, 1.0 / 3.0);
  const auto h = sample_k_field(
      load_experiment_text(plate(fmt::format("gradient = \"homogeneous\"\nE = {}\nrho = 1200.0\nG0 = 100.0", E_tip),
                                 "rhs = \"bond_based\""),
                           "j.toml"),
      K, E_tip, 1.0 / 3.0);
  const double with8 = v.at("r8").J, with15 = v.at("r15").J, ref = h.at("r8").J;
  const double without8 = with8 - v.at("r8").area, without15 = with15 - v.at("r15").area;
  MESSAGE("graded: with the area term J = " << with8 << ", " << with15 << " J/m^2; without " << without8 << ", "
                                             << without15 << "; homogeneous E_tip plate " << ref);
  CHECK(rel(with15, with8) < 0.10);
  CHECK(rel(with8, ref) < 0.10);
  CHECK(rel(with15, ref) < 0.10);
  CHECK(rel(without15, without8) > 0.10);
}

TEST_CASE("j_integral: bad input is refused with the key, and a disk meeting another crack is invalid") {
  const std::string base = plate("gradient = \"homogeneous\"\nE = 3.0e9\nrho = 1200.0\nG0 = 100.0", "");
  const auto refused = [&](const std::string& probe, const std::string& key) {
    try {
      load_experiment_text(base + "[[probe]]\nname = \"bad\"\nkind = \"j_integral\"\n" + probe + "\n", "j.toml");
    } catch (const InputError& e) {
      CHECK_MESSAGE(std::string(e.what()).find(key) != std::string::npos, e.what());
      return true;
    }
    return false;
  };
  CHECK(refused("point = [0.02, 0.02]\ncrack = 0\nradius = 0.005", "crack"));   // both
  CHECK(refused("radius = 0.005", "point"));                                    // neither
  CHECK(refused("point = [0.02, 0.02]\nradius = 0.0", "radius"));               // not positive
  CHECK(refused("point = [0.02, 0.02]\nradius = -1.0", "radius"));
  CHECK(refused("crack = 1\nradius = 0.005", "crack"));                         // no such crack
  CHECK(refused("crack = -2\nradius = 0.005", "crack"));
  CHECK(refused("point = [0.035, 0.02]\nradius = 0.01", "radius"));            // leaves the plate
  CHECK(refused("point = [0.02]\nradius = 0.005", "point"));
  CHECK(refused("point = [nan, 0.02]\nradius = 0.005", "point"));
  CHECK(refused("point = [0.02, 0.02]\nradius = nan", "radius"));
  CHECK(refused("point = [0.02, 0.02]\nradius = inf", "radius"));

  // A second crack 3 mm above the tip: the 8 mm disk meets it, so the probe is invalid (J null).
  const ExperimentConfig cfg = load_experiment_text(
      base + "[[crack]]\nfrom = [0.022, 0.023]\nto = [0.030, 0.023]\n", "j.toml");
  const auto v = sample_k_field(cfg, 0.2e6, 3.0e9, 1.0 / 3.0);
  CHECK_FALSE(v.at("r8").valid);
  CHECK_FALSE(v.at("r15").valid);

  // A central crack from x = 20 to 35 mm: a point probe on its tip at 20 mm is valid with a
  // radius of 8 mm, invalid with 16 mm, whose disk holds the crack's other tip.
  std::string central = base.substr(0, base.find("[[crack]]")) +
                        "[[crack]]\nfrom = [0.020, 0.020]\nto = [0.035, 0.020]\n[time]\nend = 1.0e-6\ndt = 1.0e-8\n";
  for (const char* r : {"0.008", "0.016"})
    central += fmt::format("[[probe]]\nname = \"r{}\"\nkind = \"j_integral\"\npoint = [0.020, 0.020]\nradius = {}\n", r + 2, r);
  const auto w = sample_k_field(load_experiment_text(central, "j.toml"), 0.2e6, 3.0e9, 1.0 / 3.0);
  CHECK(w.at("r008").valid);
  CHECK_FALSE(w.at("r016").valid);
}
