// history.csv: one row at t0 and one at every history sample, with the columns every observer
// declares (HistoryColumn), after the time; the header names each column with its unit,
// "name [unit]". Each row is flushed and checked, so the file is valid up to its last row at
// every instant, and a write error (a full disk) stops the run instead of truncating the file
// silently. With RunOptions::keep_results the rows are kept in memory too.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <limits>

#include <fmt/core.h>

#include "pdlab/observer.hpp"

namespace pdlab {
namespace {

class HistoryObserver final : public Observer {
public:
  std::string name() const override { return "history"; }
  Phase phase() const override { return Phase::record; }  // after every observer whose columns it writes

  void start(RunContext& c) override {
    cols_.clear();
    cols_.push_back({"time", "s", {}, 9});
    for (Observer* o : c.observers)
      if (o != this) o->columns(cols_);
    for (const SolverColumn& sc : c.integ.history_columns())
      cols_.push_back({sc.name, sc.unit, [f = sc.value] { return std::optional<double>(f()); }, 9, sc.integer});
    keep_ = c.result && (c.opt.keep_results || !c.writes_files());
    if (keep_) {
      c.result->history_columns.clear(), c.result->history_units.clear();
      for (const auto& col : cols_) c.result->history_columns.push_back(col.name), c.result->history_units.push_back(col.unit);
    }
    if (c.writes_files() && c.ranks.writer()) {  // an MPI run's history.csv: rank 0's
      path_ = (std::filesystem::path(c.opt.out_dir) / "history.csv").string();
      file_.open(path_, std::ios::trunc);
    }
    if (c.resumed) {
      const std::string saved = std::move(text_);
      text_.clear();
      write(saved);
      return;
    }
    std::string h;
    for (const auto& col : cols_) h += (h.empty() ? "" : ",") + col.name + " [" + col.unit + "]";
    write(h + "\n");
    row(c, c.integ.time());
  }

  void sample(RunContext& c, const Stop& s) override {
    if (s.history) row(c, s.t);
  }

  void save(nlohmann::json& m, Checkpoint&, const std::string&) const override { m = {{"text", text_}}; }
  void restore(const nlohmann::json& m, const Checkpoint&, const std::string&) override { text_ = m.at("text").get<std::string>(); }

  void finish(RunContext& c, RunEnd& end) override {
    if (keep_) c.result->history = parsed_rows();
    if (!file_.is_open()) return;
    file_.close();
    if (end.status == "completed" && file_.fail()) {
      end.status = "failed", end.exit_code = kExitFailure;
      end.message = fmt::format("cannot write {}: {}", path_, std::strerror(errno));
    }
  }

private:
  void row(RunContext&, double t) {
    std::string r = fmt::format("{:.9e}", t);
    for (size_t k = 1; k < cols_.size(); ++k) {
      const HistoryColumn& col = cols_[k];
      const std::optional<double> v = col.value();
      r += ',';
      if (v) r += col.integer ? fmt::format("{}", static_cast<long long>(*v)) : fmt::format("{:.{}e}", *v, col.digits);
    }
    write(r + "\n");
  }
  // The rows as written (empty cells: NaN), for RunResult::history.
  std::vector<std::vector<double>> parsed_rows() const {
    std::vector<std::vector<double>> rows;
    size_t pos = text_.find('\n');  // after the header
    while (pos != std::string::npos && pos + 1 < text_.size()) {
      const size_t end = text_.find('\n', pos + 1);
      const std::string line = text_.substr(pos + 1, end - pos - 1);
      std::vector<double> vals;
      size_t a = 0;
      while (a <= line.size()) {
        const size_t b = std::min(line.find(',', a), line.size());
        vals.push_back(b > a ? std::strtod(line.c_str() + a, nullptr) : std::numeric_limits<double>::quiet_NaN());
        a = b + 1;
      }
      rows.push_back(std::move(vals));
      pos = end;
    }
    return rows;
  }
  void write(const std::string& text) {
    if (file_.is_open()) {
      file_ << text;
      file_.flush();
      if (!file_) throw std::runtime_error(fmt::format("cannot write {}: {}", path_, std::strerror(errno)));
    }
    text_ += text;
  }

  std::vector<HistoryColumn> cols_;
  std::string path_, text_;  // text_: everything written so far (checkpoints record it)
  std::ofstream file_;
  bool keep_ = false;
};

}  // namespace

void register_history_observer() {
  Registry<Observer>::instance().add({.name = "history",
                                      .summary = "history.csv: a row of every observer column at each history sample",
                                      .citation = "",
                                      .params = {},
                                      .make = [](const ParamValues&) { return std::make_unique<HistoryObserver>(); },
                                      .check = nullptr,
                                      .in_every_run = true});
}

}  // namespace pdlab
