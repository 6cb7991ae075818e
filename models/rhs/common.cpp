// The shared base of the force models (common.hpp): row templates and work units, the anchor
// point, the instruction-set parameter.
#include "common.hpp"

#include <cmath>
#include <cstring>
#include <unordered_map>

#include "pdlab/decomposition.hpp"
#include "pdlab/error.hpp"

namespace pdlab::rhs {

std::vector<double> inverse_density(const Points& P) {
  std::vector<double> r(P.n);
  for (size_t i = 0; i < P.n; ++i) r[i] = 1.0 / P.rho[i];
  return r;
}

template <class Real>
void Layout<Real>::build(const Points& P, const BondFamily& B) {
  constexpr uint32_t K = bondk::kLanes;
  const auto padded = [](uint32_t m) { return (m + K - 1) / K * K; };
  const uint32_t n = static_cast<uint32_t>(P.n);
  // Row templates, deduplicated by their bytes: per bond dj and (xi_x, xi_y, |xi|, |xi|^2) in Real.
  std::unordered_map<std::string, uint32_t> seen;
  std::vector<uint32_t> tid(n), tstart;
  std::string key;
  constexpr size_t stride = sizeof(int32_t) + 4 * sizeof(Real);
  dj.clear(), xx.clear(), xy.clear(), len.clear(), len2.clear();
  for (uint32_t i = 0; i < n; ++i) {
    key.clear();
    for (uint32_t k = B.offset[i]; k < B.offset[i + 1]; ++k) {
      const uint32_t j = B.nbr[k];
      const int32_t d = static_cast<int32_t>(static_cast<int64_t>(j) - static_cast<int64_t>(i));
      const Real e[4] = {static_cast<Real>(P.x[j] - P.x[i]), static_cast<Real>(P.y[j] - P.y[i]),
                         static_cast<Real>(B.len[k]), static_cast<Real>(B.len[k] * B.len[k])};
      key.append(reinterpret_cast<const char*>(&d), sizeof d);
      key.append(reinterpret_cast<const char*>(e), sizeof e);
    }
    const auto [it, fresh] = seen.try_emplace(key, static_cast<uint32_t>(tstart.size()));
    if (fresh) {
      tstart.push_back(static_cast<uint32_t>(dj.size()));
      const uint32_t nk = B.offset[i + 1] - B.offset[i];
      for (uint32_t b = 0; b < padded(nk); ++b) {
        int32_t d = 0;
        Real e[4] = {1, 0, 1, 1};  // inert padding: eta = 0, so d = 0, and every constant is 0
        if (b < nk) {
          std::memcpy(&d, key.data() + stride * b, sizeof d);
          std::memcpy(e, key.data() + stride * b + sizeof d, sizeof e);
        }
        dj.push_back(d), xx.push_back(e[0]), xy.push_back(e[1]), len.push_back(e[2]), len2.push_back(e[3]);
      }
    }
    tid[i] = it->second;
  }
  // Work units: runs of consecutive rows with one template, cut into groups of up to kLanes
  // rows; runs (or remainders) shorter than kMinGroup go row by row. Points not on a lattice go
  // row by row throughout: a group's rows sum in another order than single rows, and where its
  // runs lie depends on the neighbours' index offsets, which one rank's numbering of a curve
  // range and its ghosts changes (decomposition.hpp), so grouping would make an owned point's
  // sum depend on the rank count. A single row's sum depends on its bonds' order and values only.
  // (On a lattice, strips keep every owned row's offsets and no run crosses a strip's edge.)
  const bool grouped = P.on_lattice;
  units.clear();
  cost.assign(1, 0);
  uint32_t pk = 0;
  for (uint32_t i = 0; i < n;) {
    uint32_t e = i + 1;
    while (grouped && e < n && tid[e] == tid[i]) ++e;
    const uint32_t nb = B.offset[i + 1] - B.offset[i];
    for (uint32_t s = i; s < e;) {
      const uint32_t m = std::min(K, e - s);
      if (m >= bondk::kMinGroup) {
        units.push_back({s, m, nb, tstart[tid[i]], pk});
        pk += K * nb;
        cost.push_back(cost.back() + K * nb);
      } else {
        for (uint32_t r = s; r < s + m; ++r) {
          units.push_back({r, 0, nb, tstart[tid[i]], pk});
          pk += padded(nb);
          cost.push_back(cost.back() + 2 * padded(nb));  // see `cost`
        }
      }
      s += m;
    }
    i = e;
  }
  slots = pk;
}
template struct Layout<float>;
template struct Layout<double>;

uint32_t relative_anchor(const Points& P) {
  if (P.anchor != SIZE_MAX) return static_cast<uint32_t>(P.anchor);  // the whole plate's (model.hpp)
  return static_cast<uint32_t>(anchor_point(P));                      // decomposition.hpp
}

ParamSpec simd_param() {
  return {.name = "simd", .kind = ParamSpec::Kind::String, .default_value = "auto",
          .doc = "instruction set of the loops: auto (the widest this CPU has), avx512, avx2 or scalar; all give "
                 "bitwise-identical results",
          .choices = {"auto", "avx512", "avx2", "scalar"}};
}

ParamSpec precision_param(const std::string& doc) {
  return {.name = "precision", .kind = ParamSpec::Kind::String, .default_value = "mixed", .doc = doc,
          .choices = {"mixed", "double"}};
}

bondk::Isa isa_param(const ParamValues& p, const std::string& key) {
  const std::string& simd = p.string("simd");
  if (simd == "auto") return bondk::best_isa();
  const bondk::Isa isa = simd == "avx512" ? bondk::Isa::Avx512 : simd == "avx2" ? bondk::Isa::Avx2 : bondk::Isa::Scalar;
  if (!bondk::isa_supported(isa))
    throw InputError("", 0, key, std::string("this CPU lacks ") + bondk::isa_name(isa) + ": use auto, or a narrower one");
  return isa;
}

}  // namespace pdlab::rhs
