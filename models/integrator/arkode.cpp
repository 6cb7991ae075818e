// Explicit Runge-Kutta integration through SUNDIALS ARKODE (ERKStep, SUNDIALS 6.4; Reynolds et
// al., "ARKODE: a flexible IVP solver infrastructure", ACM TOMS 49 (2023)). The PD equation of
// motion is integrated as the first-order system
//   y = [u, v],   y' = f(t, y) = [v, a(t, u)],   a from System::acceleration,
// with any of the 15 explicit Butcher tables SUNDIALS 6.4 ships (the ARKODE_ERKTableID enum).
//
// [time.arkode]
//   method               the table's name, e.g. ARKODE_BOGACKI_SHAMPINE_4_2_3 (6.4 has no
//                        ARKODE_FORWARD_EULER_1_1; ARKODE_KNOTH_WOLKE_3_3 has no embedding and so
//                        runs only with a fixed step).
//   adaptive = false     fixed step h = [time] dt (ERKStepSetFixedStep: no error test at all);
//   adaptive = true      embedded error control, [time] dt is only the first step.
//   rtol, atol           the error test, on the weighted RMS norm of the local error estimate:
//                        || e_i / (rtol |y_i| + atol_i) || <= 1, with vector tolerances
//                          atol_i = atol         for the displacements u [m],
//                          atol_i = atol / t_c   for the velocities v [m/s],
//                        t_c = velocity_scale_time (0: the [time] step, dt or safety x stable dt).
//                        Why t_c = dt: a velocity error dv displaces points by dv dt within one
//                        step, so weighting v by atol/dt makes both halves of the state hold the
//                        same displacement error per step, and one atol (in m) means the same
//                        thing for u and v.
//
// State and hooks. ARKODE's output vector wraps System::state (N_VMake_Serial, no copy per step).
// ERKStep evolves that vector in place: during a step it holds stage values, and when the
// post-process hook (ERKStepSetPostprocessStepFn) runs after each accepted step it holds the
// accepted [u, v]. The hook breaks bonds (System::break_bonds) and then calls System::after_step,
// as velocity Verlet does. C++ exceptions never cross SUNDIALS' C frames: the hook and the
// right-hand side catch everything, store it, return -1 (ARKODE stops), and advance_to rethrows.
// ARKODE answers a failed hook by copying its previous step's state into the output vector; the
// hook keeps the accepted state, and advance_to puts it back, so that what the observers saw (and
// a final checkpoint saves) is the state at time() after steps().
//
// Vector operations (arkode_vector.hpp): the vector's operations are pdlab's, threaded over the
// run's OpenMP threads, with the stage sums fused into one pass; each entry bit for bit the serial
// vector's, and the error test's norm summed in one process's order. Per stage, besides the model,
// f's first half is v: the stage's sum writes it there while it computes the stage
// (arkode_ops::StageCopy, active during ERKStepEvolve), and the right-hand side copies it only
// where the sum did not (the first stage, and the first step before the stages' vectors are
// known); the solution's sum checks the new state for NaN and Inf on the way, for the step's
// fault check (System::set_state_check). Per step ERKStep adds its own copies (the state into its history, f at the step's end
// for the next step's first stage) and the error weights: when adaptive in one pass
// (ERKStepWFtolerances; the same arithmetic as ERKStepSVtolerances' three passes), at a fixed
// step the constant of ERKStep's own function there, written once (small_weights). Dense output is Lagrange of degree 0: the state at the step's
// end, copied once per step, which is all a stop time needs (ARKODE lands a step on it).
//
// Bond breaking changes f. ERKStep 6.4 evaluates f(t_n, y_n) afresh after every step, once the
// hook broke bonds (ARK_FULLRHS_START, since a post-process hook is set), and uses it as the next
// step's first stage: exactly `stages` evaluations per step (counted at each hook in
// tests/test_arkode.cpp), so no ERKStepReset is needed when bonds broke. Where the model fuses
// breaking with the force (RightHandSide::Capabilities::fused_break_force), the run is on one
// process and no load prescribes a motion (which would move the state after the hook), the hook
// breaks bonds and evaluates that first stage in one pass (System::break_and_accelerate, bit for
// bit the two in turn), and the right-hand side ERKStep then asks for at that state and time is
// the one kept: one pass over the bonds per step less.
//
// Adaptive steps: ARKODE keeps h unchanged while its controller's growth factor lies in [1, 1.5]
// (ERKStepSetFixedStepBounds), so a run can sit at its first step for long stretches. Nothing
// caps h at the stable estimate: the error test is what rejects unstable steps.
//
// Stop times. advance_to sets ERKStepSetStopTime(t_stop) and evolves in ARK_NORMAL mode; ARKODE
// shortens the last step to land on t_stop (in fixed-step mode too; the next interval restarts
// with the full dt) and returns the state there. The post-process hook reports ERKStepGetLastStep
// one step late in 6.4, so the step sizes in stats() are the differences of the hook's times.
//
// Checkpoints. A resumed run starts a new ERKStep at the checkpoint's time and state; what the
// old one held beyond them is pdlab's own, saved with the checkpoint, so that the new one takes
// the same steps bit for bit:
//   fixed step   nothing (every step is dt, or shortened to land on a stop time);
//   adaptive     the step controller. SUNDIALS 6.4 cannot give back its error history or the
//                step it will take next, so the controller is pdlab's (ERKStepSetAdaptivityFn):
//                ERKStep's default, the PI controller h' = h e^(-k1/p) e_prev^(k2/p) (k1 = 0.8,
//                k2 = 0.31, e = bias x the error norm, bias 1.2; p the embedding's order) with
//                the history e_prev kept here, and ERKStep's own bounds set explicitly to their
//                defaults (safety 0.99, growth at most 25, or 10^4 on the first step, at least
//                0.1, the [1, 1.5] window above, 0.3 after repeated failures). The hook records
//                what ARKODE then makes of the controller's answer (its bounds, reproduced in
//                predicted_eta), from which the resumed run's first step is h eta -- or, where
//                that would pass the stop time, ARKODE's shortened step h ((t_stop - t)(1 - 4
//                eps) / h) -- given as ERKStepSetInitStep, with the first-step growth bound set
//                to the later steps' 25. Each step's first attempt is checked against this
//                prediction (stats: step_predictions_missed, absent when none was).
//   both         the step count, the accepted step sizes (stats), and the counts ARKODE keeps
//                (attempts, its right-hand sides, error test failures), as offsets.
//
// Over MPI ranks (docs/scaling.md). ARKODE's vector is SUNDIALS' parallel vector
// (nvector_parallel) over the owned points, [u_owned, v_owned] on each rank in a buffer of its
// own; its global length is one process's, 4 N. The right-hand side puts a stage's owned u into
// a copy of the held displacements, whose ghosts System::acceleration fills from their owners,
// and returns [v_owned, a_owned]. The post-process hook copies the accepted owned state into
// System::state, fills its ghosts, breaks bonds and runs the observers, then copies the owned
// state back (prescribed motions set it). The vector's operations are pdlab's
// (arkode_vector.hpp) on the rank's part; its weighted RMS norm, which SUNDIALS' parallel vector
// sums rank by rank and adds in MPI_Allreduce's order, is a sum that continues from rank to rank
// in rank order (comm::ordered_sum), the u half and then the v half as one process's vector lays
// them out, so that adaptive steps too are bit for bit one process's on any number of ranks. The
// price: two passes of size() - 1 hops per norm, one norm per step (ARKODE's check of the
// tolerances) and one per attempt when adaptive (the error test).
#include <arkode/arkode_erkstep.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#ifdef PDLAB_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only (comm.cpp)
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#include <nvector/nvector_parallel.h>
#endif

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <exception>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/comm.hpp"
#include "pdlab/error.hpp"
#include "pdlab/integrator.hpp"
#include "arkode_vector.hpp"

namespace pdlab {
namespace {

struct ErkTable {
  const char* name;
  ARKODE_ERKTableID id;
};
// Every explicit table of SUNDIALS 6.4 (arkode/arkode_butcher_erk.h), by its enum name.
constexpr ErkTable kTables[] = {
    {"ARKODE_HEUN_EULER_2_1_2", ARKODE_HEUN_EULER_2_1_2},
    {"ARKODE_BOGACKI_SHAMPINE_4_2_3", ARKODE_BOGACKI_SHAMPINE_4_2_3},
    {"ARKODE_ARK324L2SA_ERK_4_2_3", ARKODE_ARK324L2SA_ERK_4_2_3},
    {"ARKODE_ZONNEVELD_5_3_4", ARKODE_ZONNEVELD_5_3_4},
    {"ARKODE_ARK436L2SA_ERK_6_3_4", ARKODE_ARK436L2SA_ERK_6_3_4},
    {"ARKODE_SAYFY_ABURUB_6_3_4", ARKODE_SAYFY_ABURUB_6_3_4},
    {"ARKODE_CASH_KARP_6_4_5", ARKODE_CASH_KARP_6_4_5},
    {"ARKODE_FEHLBERG_6_4_5", ARKODE_FEHLBERG_6_4_5},
    {"ARKODE_DORMAND_PRINCE_7_4_5", ARKODE_DORMAND_PRINCE_7_4_5},
    {"ARKODE_ARK548L2SA_ERK_8_4_5", ARKODE_ARK548L2SA_ERK_8_4_5},
    {"ARKODE_VERNER_8_5_6", ARKODE_VERNER_8_5_6},
    {"ARKODE_FEHLBERG_13_7_8", ARKODE_FEHLBERG_13_7_8},
    {"ARKODE_KNOTH_WOLKE_3_3", ARKODE_KNOTH_WOLKE_3_3},
    {"ARKODE_ARK437L2SA_ERK_7_3_4", ARKODE_ARK437L2SA_ERK_7_3_4},
    {"ARKODE_ARK548L2SAb_ERK_8_4_5", ARKODE_ARK548L2SAb_ERK_8_4_5},
};
static_assert(std::size(kTables) == ARKODE_MAX_ERK_NUM - ARKODE_MIN_ERK_NUM + 1,
              "kTables must list every ARKODE_ERKTableID of this SUNDIALS");

std::vector<std::string> table_names() {
  std::vector<std::string> out;
  for (const auto& t : kTables) out.emplace_back(t.name);
  return out;
}

struct TableInfo {
  int order = 0, embedded_order = 0, stages = 0;
  bool embedded = false;
};

TableInfo table_info(ARKODE_ERKTableID id) {
  ARKodeButcherTable B = ARKodeButcherTable_LoadERK(id);
  if (!B) throw std::runtime_error(fmt::format("arkode: SUNDIALS could not load ERK table {}", static_cast<int>(id)));
  TableInfo info{B->q, B->p, B->stages, B->d != nullptr};
  ARKodeButcherTable_Free(B);
  return info;
}

// ERKStep's step controller as pdlab runs it (header comment): the default PI controller's
// constants and the bounds ARKODE applies to its answer, all set explicitly.
struct ControllerConstants {
  static constexpr double k1 = 0.8, k2 = 0.31, bias = 1.2;  // ERKStepSetDefaults, SUNDIALS 6.4
  static constexpr double safety = 0.99, growth = 25.0, first_growth = 1.0e4, min_reduction = 0.1;
  static constexpr double fail_growth = 0.3;                // after small_nef failures of one step
  static constexpr int small_nef = 2;
  static constexpr double window_lo = 1.0, window_hi = 1.5;  // ERKStepSetFixedStepBounds
  static constexpr double cfl = 0.5;                        // no stability limit is set: unused
  static constexpr double tiny = 1.0e-10;                   // arkode_impl.h TINY: floor of the errors
};

// ARKODE's counts of one ERKStep instance and those of the instances before it (a resumed run).
struct Counts {
  long attempts = 0, steps = 0, rhs = 0, error_fails = 0;
};

class ArkodeErk final : public Integrator {
public:
  ArkodeErk(std::string method, ARKODE_ERKTableID id, bool adaptive, double rtol, double atol, double t_char)
      : method_(std::move(method)), id_(id), table_(table_info(id)), adaptive_(adaptive), rtol_(rtol), atol_(atol),
        t_char_(t_char) {}
  ArkodeErk(const ArkodeErk&) = delete;
  ArkodeErk& operator=(const ArkodeErk&) = delete;
  ~ArkodeErk() override { release(); }

  void init(System& sys, double t0, double dt) override {
    release();
    sys_ = &sys;
    t_ = t0;
    dt_ = dt;
    steps_ = 0;
    failed_ = false;
    pending_ = nullptr;
    accepted_h_.clear();
    before_ = at_hook_ = {};
    ctl_ = {};
    resume_step_ = false;
    missed_ = 0;
    uncount_ = first_counted_ = false;
    create(t0, ControllerConstants::first_growth);
  }

  void advance_to(double t_stop) override {
    if (!mem_) throw std::logic_error("arkode: advance_to before init");
    if (failed_) throw std::logic_error("arkode: advance_to after a failed step");
    if (!(t_stop > t_)) return;
    check(ERKStepSetStopTime(mem_, t_stop), "ERKStepSetStopTime");  // cleared by ARKODE once reached
    t_stop_ = t_stop;
    if (resume_step_) {  // a resumed adaptive run: the step the interrupted one would have taken
      check(ERKStepSetInitStep(mem_, next_step()), "ERKStepSetInitStep");
      resume_step_ = false;
    }
    double tret = t_;
    last_error_.clear();
    int flag = 0;
    {
      const arkode_ops::StageCopyScope stage_copy(stage_copy_);
      flag = ERKStepEvolve(mem_, t_stop, y_, &tret, ARK_NORMAL);
    }
    if (split_ && flag >= 0 && !pending_) scatter(N_VGetArrayPointer(y_), *sys_);  // y_ is System::state where not split
    if (pending_) {
      failed_ = true;
      if (!kept_.empty()) std::copy(kept_.begin(), kept_.end(), sys_->state().y().begin()), kept_.clear();  // ARKODE put its previous state there
      std::exception_ptr e = pending_;
      pending_ = nullptr;
      std::rethrow_exception(e);
    }
    if (flag < 0) {
      failed_ = true;
      const std::string what = fmt::format("arkode ({}): ERKStepEvolve to t = {:.6g} s failed with {}{}{}", method_,
                                           t_stop, ERKStepGetReturnFlagName(flag), last_error_.empty() ? "" : ": ",
                                           last_error_);
      // Numerical failures (the error test cannot be met, or the step collapsed) mean the state
      // left the physical range; the driver reports those as an unstable run.
      if (flag == ARK_ERR_FAILURE || flag == ARK_TOO_MUCH_ACC || flag == ARK_TOO_MUCH_WORK)
        throw UnstableError(what, steps_, t_);
      throw std::runtime_error(what);
    }
    t_ = t_stop;  // tret == t_stop (ARK_TSTOP_RETURN)
  }

  bool can_decompose() const override { return true; }
  bool can_checkpoint() const override { return true; }
  double time() const override { return t_; }
  long steps() const override { return steps_; }

  // Called between accepted steps: in the hook (from System::after_step) or after advance_to threw
  // from it; either way ARKODE's counts are those the hook recorded.
  void save_state(nlohmann::json& s, std::vector<double>& arrays) const override {
    s = {{"method", method_},           {"adaptive", adaptive_},          {"t", t_},
         {"steps", steps_},             {"attempts", at_hook_.attempts},  {"arkode_steps", at_hook_.steps},
         {"rhs", at_hook_.rhs},         {"error_fails", at_hook_.error_fails},
         {"first_stage_counted", first_counted_}};
    if (adaptive_) s["h"] = h_, s["eta"] = eta_, s["error_history"] = ctl_.e0, s["missed"] = missed_;
    arrays = accepted_h_;
  }

  void restore_state(const nlohmann::json& s, const std::vector<double>& arrays) override {
    if (!sys_) throw std::logic_error("arkode: restore_state before init");
    if (s.at("method").get<std::string>() != method_ || s.at("adaptive").get<bool>() != adaptive_)
      throw std::runtime_error(fmt::format("checkpoint: written by arkode {} ({}), this run is {} ({})",
                                           s.at("method").get<std::string>(),
                                           s.at("adaptive").get<bool>() ? "adaptive" : "fixed step", method_,
                                           adaptive_ ? "adaptive" : "fixed step"));
    t_ = s.at("t").get<double>();
    steps_ = s.at("steps").get<long>();
    before_ = {s.at("attempts").get<long>(), s.at("arkode_steps").get<long>(), s.at("rhs").get<long>(),
               s.at("error_fails").get<long>()};
    at_hook_ = before_;
    if (adaptive_) {
      if (arrays.size() != static_cast<size_t>(steps_)) throw std::runtime_error("checkpoint: arkode step sizes of the wrong count");
      h_ = s.at("h").get<double>(), eta_ = s.at("eta").get<double>(), missed_ = s.at("missed").get<long>();
      ctl_ = {};
      ctl_.e0 = s.at("error_history").get<double>();
      accepted_h_ = arrays;
    }
    release();
    create(t_, ControllerConstants::growth);  // on the state the driver restored
    resume_step_ = adaptive_;
    uncount_ = s.at("first_stage_counted").get<bool>();
  }

  nlohmann::json stats() const override {
    nlohmann::json j = {{"method", method_},
                        {"order", table_.order},
                        {"stages", table_.stages},
                        {"adaptive", adaptive_},
                        {"steps", steps_},
                        {"rejected_steps", 0},
                        {"rhs_evaluations", sys_ ? sys_->counters().rhs_evaluations : 0}};
    if (!adaptive_) j["dt"] = dt_;
    if (mem_) {
      const Counts c = counts();
      j["rejected_steps"] = c.attempts - c.steps;
      j["error_test_fails"] = c.error_fails;
      j["rhs_evaluations_arkode"] = c.rhs;
      if (steps_ > 0) j["rhs_per_step"] = static_cast<double>(c.rhs) / static_cast<double>(steps_);
    }
    if (adaptive_) {
      j["rtol"] = rtol_;
      j["atol"] = atol_;
      j["velocity_scale_time"] = t_char_ > 0 ? t_char_ : dt_;
      if (!accepted_h_.empty()) {
        std::vector<double> h = accepted_h_;
        auto mid = h.begin() + static_cast<long>(h.size() / 2);
        std::nth_element(h.begin(), mid, h.end());
        j["median_step"] = *mid;
        j["min_step"] = *std::min_element(h.begin(), h.end());
        j["max_step"] = *std::max_element(h.begin(), h.end());
      }
      if (missed_ > 0) j["step_predictions_missed"] = missed_;
    }
    return j;
  }

private:
  // A new ERKStep at t0 on the System's state; first_growth bounds its first step's growth.
  void create(double t0, double first_growth) {
    if (SUNContext_Create(nullptr, &ctx_) != 0) throw std::runtime_error("arkode: SUNContext_Create failed");
    make_vector(*sys_);
    mem_ = ERKStepCreate(&ArkodeErk::rhs, t0, y_, ctx_);
    if (!mem_) throw std::runtime_error("arkode: ERKStepCreate failed");
    weights_set_ = nullptr;
    stage_copy_ = {};
    stage_copy_.y = N_VGetArrayPointer(y_);
    stage_copy_.length = static_cast<sunindextype>(split_ ? 4 * owned_ : 4 * sys_->n());
    stage_copy_.stages = table_.stages;
    check(ERKStepSetErrHandlerFn(mem_, &ArkodeErk::error_handler, this), "ERKStepSetErrHandlerFn");
    check(ERKStepSetUserData(mem_, this), "ERKStepSetUserData");
    check(ERKStepSetTableNum(mem_, id_), "ERKStepSetTableNum");
    check(ERKStepSetMaxNumSteps(mem_, 2000000000L), "ERKStepSetMaxNumSteps");  // per call; 500 by default
    check(ERKStepSetInterpolantType(mem_, ARK_INTERP_LAGRANGE), "ERKStepSetInterpolantType");
    check(ERKStepSetInterpolantDegree(mem_, 0), "ERKStepSetInterpolantDegree");
    check(ERKStepSetPostprocessStepFn(mem_, &ArkodeErk::post_step), "ERKStepSetPostprocessStepFn");
    const System& S = *sys_;
    fuse_ = !split_ && S.config().model.fracture && S.model().capabilities().fused_break_force &&
            std::none_of(S.loads().begin(), S.loads().end(), [](const LoadSlot& L) { return L.prescribed != 0; });
    ahead_ = false;
    if (fuse_) next_a_.assign(2 * S.n(), 0.0);
    if (!adaptive_) {
      check(ERKStepSetFixedStep(mem_, dt_), "ERKStepSetFixedStep");
      check(ERKStepWFtolerances(mem_, &ArkodeErk::small_weights), "ERKStepWFtolerances");
      return;
    }
    // The error weights 1 / (rtol |y_i| + atol_i): u's atol, v's atol / t_c, on this rank's entries.
    const double tc = t_char_ > 0 ? t_char_ : dt_;
    const size_t len = static_cast<size_t>(split_ ? 4 * owned_ : 4 * sys_->n());
    weights_atol_.assign(len, atol_);
    std::fill(weights_atol_.begin() + static_cast<long>(len / 2), weights_atol_.end(), atol_ / tc);
    check(ERKStepWFtolerances(mem_, &ArkodeErk::error_weights), "ERKStepWFtolerances");
    using C = ControllerConstants;
    check(ERKStepSetAdaptivityFn(mem_, &ArkodeErk::controller, this), "ERKStepSetAdaptivityFn");
    check(ERKStepSetErrorBias(mem_, C::bias), "ERKStepSetErrorBias");
    check(ERKStepSetSafetyFactor(mem_, C::safety), "ERKStepSetSafetyFactor");
    check(ERKStepSetMaxGrowth(mem_, C::growth), "ERKStepSetMaxGrowth");
    check(ERKStepSetMaxFirstGrowth(mem_, first_growth), "ERKStepSetMaxFirstGrowth");
    check(ERKStepSetMinReduction(mem_, C::min_reduction), "ERKStepSetMinReduction");
    check(ERKStepSetMaxEFailGrowth(mem_, C::fail_growth), "ERKStepSetMaxEFailGrowth");
    check(ERKStepSetSmallNumEFails(mem_, C::small_nef), "ERKStepSetSmallNumEFails");
    check(ERKStepSetFixedStepBounds(mem_, C::window_lo, C::window_hi), "ERKStepSetFixedStepBounds");
    check(ERKStepSetCFLFraction(mem_, C::cfl), "ERKStepSetCFLFraction");
    check(ERKStepSetInitStep(mem_, dt_), "ERKStepSetInitStep");
    first_growth_ = first_growth;
    ctl_.first = true;
  }

  // ARKODE's counts now, with those of the instances before this one.
  Counts counts() const {
    long attempts = 0, nst = 0, nfe = 0, etf = 0;
    ERKStepGetNumStepAttempts(mem_, &attempts);
    ERKStepGetNumSteps(mem_, &nst);
    ERKStepGetNumRhsEvals(mem_, &nfe);
    ERKStepGetNumErrTestFails(mem_, &etf);
    return {before_.attempts + attempts, before_.steps + nst, before_.rhs + nfe, before_.error_fails + etf};
  }

  // The step ARKODE takes after the last accepted one (at t_, of size h_, eta_ its answer): h eta,
  // or where that passes the stop time its shortened step (arkode.c, arkEvolve and arkStopTests).
  double next_step() const {
    const double hp = h_ * eta_;
    if ((t_ + hp - t_stop_) * h_ > 0) return h_ * ((t_stop_ - t_) * (1.0 - 4.0 * DBL_EPSILON) / h_);
    return hp;
  }

  // The controller's state: ARKODE's error history (ehist[0]) and what the last attempt gave.
  struct Controller {
    double e0 = 1.0;  // bias x the error norm of the last accepted step (1 before the first, as ARKODE)
    double h = 0, e = 0, eta = 1;  // the latest attempt: its step, its biased error, ARKODE's step ratio
    int attempts = 0;              // attempts of the step in progress so far
    bool first = true;             // the ERKStep instance's first step (first_growth bounds it)
  };

  // ERKStep's PI controller (arkode_adapt.c, arkAdaptPI) on pdlab's history: h1 the attempt's
  // step, e1 its biased error, p the embedding's order. It also records the step ratio ARKODE
  // makes of the answer, should the attempt pass (predicted_eta).
  static int controller(N_Vector, double, double h1, double, double, double e1, double, double, int, int p,
                        double* hnew, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    using C = ControllerConstants;
    Controller& c = self->ctl_;
    if (c.attempts == 0 && !c.first && h1 != self->next_step()) ++self->missed_;
    const double k1 = -C::k1 / p, k2 = C::k2 / p;
    const double ecur = e1 > C::tiny ? e1 : C::tiny, eprev = c.e0 > C::tiny ? c.e0 : C::tiny;
    const double h_acc = h1 * std::pow(ecur, k1) * std::pow(eprev, k2);
    *hnew = h_acc;
    const double etamax = c.attempts > 0 ? 1.0 : c.first ? self->first_growth_ : C::growth;
    c.h = h1, c.e = e1, c.eta = predicted_eta(h1, h_acc, etamax);
    ++c.attempts;
    return 0;
  }

  // What ARKODE 6.4 makes of the controller's h_acc for an attempt of step h that passes the error
  // test (arkode_adapt.c arkAdapt, then arkEvolve's bounds), etamax the growth bound of the
  // attempt; no stability limit, minimum or maximum step is set. SUNMIN/SUNMAX as ARKODE's.
  static double predicted_eta(double h, double h_acc, double etamax) {
    using C = ControllerConstants;
    const auto mn = [](double a, double b) { return a < b ? a : b; };
    const auto mx = [](double a, double b) { return a > b ? a : b; };
    const double dir = h / std::fabs(h);
    double hc = 1.0e30 * std::fabs(h);  // the default stability function gives 0: no limit
    hc *= C::cfl * dir;
    double ha = h_acc * C::safety;
    ha = dir * mn(std::fabs(ha), std::fabs(etamax * h));
    ha = dir * mx(std::fabs(ha), std::fabs(C::min_reduction * h));
    ha = dir * mn(std::fabs(ha), std::fabs(hc));
    if (std::fabs(ha) > std::fabs(h * C::window_lo * 0.999999) && std::fabs(ha) < std::fabs(h * C::window_hi * 1.000001))
      ha = h;
    double eta = ha / h;
    eta = mx(eta, 0.0 / std::fabs(h));
    eta /= mx(1.0, std::fabs(h) * 0.0 * eta);
    eta = mn(eta, etamax);
    eta = mx(eta, 0.0 / std::fabs(h));
    eta /= mx(1.0, std::fabs(h) * 0.0 * eta);
    return eta;
  }

  // At a fixed step, the weights ERKStep's own function gives there (arkEwtSetSmallReal: every
  // entry SUN_SMALL_REAL, for its check of the tolerances alone), written once per ERKStep
  // instance instead of once per step: nothing else writes ERKStep's weight vector.
  static int small_weights(N_Vector, N_Vector ewt, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    if (self->weights_set_ != ewt) N_VConst(SUN_SMALL_REAL, ewt), self->weights_set_ = ewt;
    return 0;
  }

  // ewt_i = 1 / (rtol |y_i| + atol_i), as ERKStepSVtolerances computes it, in one pass.
  static int error_weights(N_Vector y, N_Vector ewt, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    arkode_ops::error_weights(N_VGetArrayPointer(y), self->weights_atol_.data(), self->rtol_,
                              self->weights_atol_.size(), N_VGetArrayPointer(ewt));
    return 0;
  }

  // f(t, [u, v]) = [v, a(t, u)].
  static int rhs(double t, N_Vector y, N_Vector ydot, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    try {
      const double* Y = N_VGetArrayPointer(y);
      double* F = N_VGetArrayPointer(ydot);
      // f at the accepted state, which ERKStep evaluates right after the hook
      const bool first = t == self->t_ && Y == N_VGetArrayPointer(self->y_);
      const bool have_v = self->stage_copy_.take(Y, F);  // the stage's sum copied v into F
      if (self->split_) {
        self->split_rhs(t, Y, F, have_v);
      } else {
        const size_t m = 2 * self->sys_->n();
        if (self->ahead_ && first) {  // the hook's pass gave it
          self->ahead_ = false;
          if (have_v)
            arkode_ops::copy(self->next_a_.data(), m, F + m);
          else
            arkode_ops::copy2(Y + m, F, self->next_a_.data(), F + m, m);
          return 0;
        }
        self->ahead_ = false;
        if (!have_v) arkode_ops::copy(Y + m, m, F);
        self->sys_->acceleration(t, Y, F + m);
      }
      if (self->uncount_) self->sys_->uncount_evaluation(), self->uncount_ = false;  // counted before the checkpoint
      if (first) self->first_counted_ = true;
      return 0;
    } catch (...) {
      self->pending_ = std::current_exception();
      return -1;  // unrecoverable: ARKODE stops instead of retrying a smaller step
    }
  }

  // After each accepted step: break bonds on the accepted displacements, then the observers.
  static int post_step(double t, N_Vector y, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    System& S = *self->sys_;
    try {
      double* Y = N_VGetArrayPointer(y);
      if (self->split_) {
        self->scatter(Y, S);
        if (!S.config().model.fracture) S.exchange_halo(S.u());  // break_bonds fills the ghosts where it runs
      } else if (Y != S.state().y().data()) {
        std::copy(Y, Y + S.state().y().size(), S.state().y().begin());  // not in 6.4: y is the state
      }
      self->accepted(t);
      self->first_counted_ = self->fuse_;
      if (self->fuse_) {  // breaking and the next step's first stage in one pass (header comment)
        S.break_and_accelerate(t, S.u(), self->next_a_.data());
        self->ahead_ = true;
      } else {
        S.break_bonds(t, S.u());
      }
      if (const int found = self->stage_copy_.take_check(); found >= 0) S.set_state_check(found == 1);
      S.step_accepted(self->steps_, t);
      if (self->split_) self->gather(S, Y);  // the prescribed motions step_accepted set
      return 0;
    } catch (...) {
      self->pending_ = std::current_exception();
      if (!self->split_) self->kept_ = S.state().y();  // ARKODE overwrites it with its previous step's state
      return -1;
    }
  }

  // The books of an accepted step ending at t: the step count, the step sizes, ARKODE's counts
  // (a checkpoint in this hook saves them), the controller's history and the step's own h, eta.
  void accepted(double t) {
    if (adaptive_) {
      accepted_h_.push_back(t - t_);
      ctl_.e0 = ctl_.e, h_ = ctl_.h, eta_ = ctl_.eta;
      ctl_.attempts = 0, ctl_.first = false;
    }
    t_ = t;
    ++steps_;
    at_hook_ = counts();
    at_hook_.steps = steps_;  // ARKODE counts this step after the hook
  }

  // SUNDIALS' messages: errors go into the exception advance_to throws, warnings to stderr.
  static void error_handler(int code, const char*, const char* function, char* msg, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    try {
      if (code == ARK_WARNING) {
        if (self->warnings_++ < 10) fmt::print(stderr, "pdlab: arkode warning in {}: {}\n", function, msg);
      } else {
        self->last_error_ = fmt::format("{}: {}", function, msg);
      }
    } catch (...) {
    }
  }

  void check(int flag, const char* call) const {
    if (flag < 0)
      throw std::runtime_error(fmt::format("arkode: {} failed with {}{}{}", call, ERKStepGetReturnFlagName(flag),
                                           last_error_.empty() ? "" : ": ", last_error_));
  }

  // The serial vector over System::state on one process; over MPI ranks the parallel vector over
  // the owned points (header comment). Either way with pdlab's operations (arkode_vector.hpp).
  void make_vector(System& sys) {
    split_ = sys.decomposition().has_value();
    if (!split_) {
      y_ = N_VMake_Serial(static_cast<sunindextype>(4 * sys.n()), sys.state().y().data(), ctx_);
      if (!y_) throw std::runtime_error("arkode: N_VMake_Serial failed");
      arkode_ops::install(y_, false, adaptive_);  // clones copy the operations
      return;
    }
#ifdef PDLAB_MPI
    begin_ = sys.owned_begin();
    owned_ = sys.owned_end() - begin_;
    own_.assign(4 * owned_, 0.0);
    gather(sys, own_.data());
    work_u_.assign(sys.u(), sys.u() + 2 * sys.n());
    work_a_.assign(2 * sys.n(), 0.0);
    const sunindextype global = static_cast<sunindextype>(4 * sys.total_points());
    y_ = N_VMake_Parallel(*static_cast<const MPI_Comm*>(comm::native()), static_cast<sunindextype>(own_.size()), global,
                          own_.data(), ctx_);
    if (!y_) throw std::runtime_error("arkode: N_VMake_Parallel failed");
    arkode_ops::install(y_, true, adaptive_);
#else
    throw std::logic_error("arkode: a decomposed System in a build without MPI");
#endif
  }

  // The owned points' [u, v] of System::state to and from the split vector's layout.
  void gather(const System& S, double* Y) const {
    const size_t m = 2 * owned_;
    arkode_ops::copy(S.u() + 2 * begin_, m, Y);
    arkode_ops::copy(S.v() + 2 * begin_, m, Y + m);
  }
  void scatter(const double* Y, System& S) const {
    const size_t m = 2 * owned_;
    arkode_ops::copy(Y, m, S.u() + 2 * begin_);
    arkode_ops::copy(Y + m, m, S.v() + 2 * begin_);
  }

  // f = [v_owned, a_owned] for the owned [u, v] in Y; the ghosts of u come from their owners.
  // have_v: F's first half already holds v (the stage copy).
  void split_rhs(double t, const double* Y, double* F, bool have_v) {
    const size_t m = 2 * owned_;
    arkode_ops::copy(Y, m, work_u_.data() + 2 * begin_);
    sys_->acceleration(t, work_u_.data(), work_a_.data());
    if (have_v)
      arkode_ops::copy(work_a_.data() + 2 * begin_, m, F + m);
    else
      arkode_ops::copy2(Y + m, F, work_a_.data() + 2 * begin_, F + m, m);
  }

  void release() {
    if (mem_) ERKStepFree(&mem_);
    if (y_) N_VDestroy(y_);
    if (ctx_) SUNContext_Free(&ctx_);
    mem_ = nullptr;
    y_ = nullptr;
    ctx_ = nullptr;
  }

  std::string method_;
  ARKODE_ERKTableID id_;
  TableInfo table_;
  bool adaptive_;
  double rtol_, atol_, t_char_;

  System* sys_ = nullptr;
  // Over MPI ranks: the owned points [begin_, begin_ + owned_), their [u, v] (ARKODE's vector),
  // and the held displacements and accelerations the right-hand side evaluates on.
  bool split_ = false;
  size_t begin_ = 0, owned_ = 0;
  std::vector<double> own_, work_u_, work_a_;
  std::vector<double> weights_atol_;  // atol_i of the error weights, this rank's entries
  N_Vector weights_set_ = nullptr;     // the weight vector small_weights filled (fixed step)
  arkode_ops::StageCopy stage_copy_;   // the stages' copy of v into F (arkode_vector.hpp)
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  void* mem_ = nullptr;
  double t_ = 0, dt_ = 0, t_stop_ = 0;
  long steps_ = 0;
  bool failed_ = false;
  std::exception_ptr pending_;
  std::vector<double> kept_;  // the accepted state, where the hook failed (one process)
  std::string last_error_;
  int warnings_ = 0;
  std::vector<double> accepted_h_;
  // Checkpoints (header comment): ARKODE's counts before this instance and at the last hook; the
  // adaptive controller, the last accepted step h_ and ARKODE's ratio eta_ for the next one.
  Counts before_, at_hook_;
  Controller ctl_;
  double h_ = 0, eta_ = 1, first_growth_ = ControllerConstants::first_growth;
  bool resume_step_ = false;
  long missed_ = 0;  // first attempts whose step was not the predicted one
  // The hook's fused pass (header comment): a(t_, u) of the accepted state for the first stage
  // ERKStep evaluates next. first_counted_: System::rhs_evaluations already counts that stage (the
  // fused pass, or the evaluation after the hook, ran); uncount_: the checkpoint counted it, and
  // the resumed instance evaluates it again.
  bool fuse_ = false, ahead_ = false, uncount_ = false, first_counted_ = false;
  std::vector<double> next_a_;
};

std::unique_ptr<Integrator> make_arkode(const ParamValues& p) {
  const std::string& method = p.string("method");
  const auto it = std::find_if(std::begin(kTables), std::end(kTables),
                               [&](const ErkTable& t) { return method == t.name; });
  if (it == std::end(kTables))  // the config reader checks the choices; this guards direct callers
    throw InputError("", 0, "time.arkode.method", fmt::format("unknown ERK table \"{}\"", method));
  const bool adaptive = p.boolean("adaptive");
  if (adaptive && !table_info(it->id).embedded)
    throw InputError("", 0, "time.arkode.adaptive",
                     fmt::format("{} has no embedded error estimate: use adaptive = false or a table with one", method));
  return std::make_unique<ArkodeErk>(method, it->id, adaptive, p.real("rtol"), p.real("atol"),
                                     p.real("velocity_scale_time"));
}

}  // namespace

void register_arkode() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {.name = "method",
       .kind = K::String,
       .default_value = "ARKODE_BOGACKI_SHAMPINE_4_2_3",
       .doc = "explicit Butcher table of SUNDIALS 6.4 by ARKODE_ERKTableID name (a wrong name lists all 15)",
       .choices = table_names()},
      {.name = "adaptive",
       .kind = K::Bool,
       .default_value = "false",
       .doc = "false: fixed step [time] dt; true: embedded error control from dt"},
      {.name = "rtol",
       .kind = K::Real,
       .default_value = "1e-6",
       .unit = "1",
       .doc = "relative tolerance (adaptive only)",
       .min = 1e-15,
       .max = 1.0},
      {.name = "atol",
       .kind = K::Real,
       .default_value = "1e-12",
       .unit = "m",
       .doc = "absolute tolerance on u; v gets atol / velocity_scale_time (adaptive only)",
       .min = 1e-30},
      {.name = "velocity_scale_time",
       .kind = K::Real,
       .default_value = "0",
       .unit = "s",
       .doc = "t_c weighting v in the error test; 0 = the [time] step",
       .min = 0.0},
  };
  Registry<Integrator>::instance().add({"arkode", "SUNDIALS ARKODE explicit Runge-Kutta (ERKStep), fixed or adaptive step",
                                        "Reynolds et al. 2023, ACM TOMS 49; SUNDIALS 6.4 ERK tables",
                                        std::move(params), make_arkode});
}
}  // namespace pdlab
