// Small helpers the test suites share: files, temporary folders, shell commands, a model's
// energy gradient.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/core.h>

namespace pdlab::test {

namespace fs = std::filesystem;

// A per-bond array the right-hand side derives (RightHandSide::bond_array), which must exist.
template <class Sys>
const std::vector<double>& bond_array(const Sys& S, const std::string& name) {
  const std::vector<double>* a = S.model().rhs().bond_array(name);
  if (!a) throw std::runtime_error("the right-hand side has no bond array '" + name + "'");
  return *a;
}

// The largest |F + dU/du| / |F| over both components of the given points: the force the model
// gave (a, from an evaluation at S.u()) against central differences, step h, of the strain
// energy sum_i V_i W_i of the model's own strain_energy_density.
template <class Sys>
double energy_gradient_error(Sys& S, const std::vector<double>& a, const std::vector<size_t>& points, double h = 1e-9) {
  std::vector<double> W(S.n());
  const auto energy = [&] {
    S.model().rhs().strain_energy_density(S.u(), W.data());
    double e = 0;
    for (size_t i = 0; i < S.n(); ++i) e += W[i] * S.points().vol[i];
    return e;
  };
  double worst = 0;
  for (size_t q : points)
    for (int c = 0; c < 2; ++c) {
      const size_t k = 2 * q + c;
      const double u0 = S.u()[k];
      S.u()[k] = u0 + h;
      const double ep = energy();
      S.u()[k] = u0 - h;
      const double em = energy();
      S.u()[k] = u0;
      const double F = -(ep - em) / (2 * h), Fm = a[k] * S.points().rho[q] * S.points().vol[q];
      worst = std::max(worst, std::abs(F - Fm) / std::abs(Fm));
    }
  return worst;
}

inline bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// Run a shell command; its exit status (WEXITSTATUS), or -1 if it did not exit normally.
inline int shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  if (rc == -1 || !WIFEXITED(rc)) return -1;
  return WEXITSTATUS(rc);
}

inline std::string quote(const fs::path& p) { return fmt::format("'{}'", p.string()); }

// A fresh, empty folder under the system's temp folder, named by suite, tag and process, removed
// at the end of the test (kept when PDLAB_KEEP_TEST_DIRS is set, for a look after a failure).
struct TempDir {
  fs::path path;
  TempDir(const std::string& suite, const std::string& tag) {
    path = fs::temp_directory_path() / fmt::format("pdlab_{}_{}_{}", suite, tag, ::getpid());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    if (!std::getenv("PDLAB_KEEP_TEST_DIRS")) fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  fs::path operator/(const std::string& name) const { return path / name; }
};

}  // namespace pdlab::test
