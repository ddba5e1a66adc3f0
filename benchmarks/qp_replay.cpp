// qp_replay: solves every QP of one or more `.qpseq` files with the bundled
// solver, checks each answer against the stored solution, and times it.
//
//   qp_replay [--warm] [--shift S] [--repeat R] [--tol T] FILE...
//
// --warm starts each solve from the previous problem's active set (the bound
// part moved S variables forward first: S = 3 is one MPC stage of the paper's
// point-mass model). Each problem is solved R times and its time is the
// median of those. One summary line per file; exit status 1 if any problem
// is not optimal or is further than T from the stored answer.
#include <mpc/qp/qp_solver.hpp>

#include "qpseq.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

struct Options {
  bool warm = false;
  int shift = 0;
  int repeat = 11;
  double tolerance = 1e-6;
  std::vector<std::string> files;
};

int usage(const char* message) {
  std::fprintf(stderr,
               "qp_replay: %s\nusage: qp_replay [--warm] [--shift S] [--repeat R] [--tol T] "
               "FILE...\n",
               message);
  return 2;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t k = v.size() / 2;
  return v.size() % 2 ? v[k] : 0.5 * (v[k - 1] + v[k]);
}

// Error of one answer: max-norm distance to the stored x, or the relative
// objective error |J − J*| / max(1, |J*|) when only J* is stored.
double answerError(const mpc::sim::QpProblem& p, const Eigen::VectorXd& x) {
  if (p.x) return (x - *p.x).cwiseAbs().maxCoeff();
  if (p.objective) {
    const double j = 0.5 * x.dot(p.H * x) + p.f.dot(x) + p.c;
    return std::abs(j - *p.objective) / std::max(1.0, std::abs(*p.objective));
  }
  return 0.0;
}

// Replays one file; returns true when every problem was solved correctly.
bool replay(const std::string& path, const Options& opt) {
  const mpc::sim::QpSequence seq = mpc::sim::readQpSequence(path);
  if (!seq.error.empty()) {
    std::fprintf(stderr, "qp_replay: %s\n", seq.error.c_str());
    return false;
  }
  int n = 0;
  int max_m = 0;
  for (const auto& p : seq.problems) {
    n = std::max(n, static_cast<int>(p.f.size()));
    max_m = std::max(max_m, static_cast<int>(p.A.rows()));
  }
  mpc::QpSolver<double> solver(std::max(n, 1), max_m);
  using ActiveSet = mpc::QpSolver<double>::ActiveSet;
  ActiveSet previous = solver.activeSet();  // sized as the solver expects
  previous.setZero();
  ActiveSet warm = previous;
  Eigen::MatrixXd factored_h;
  std::vector<double> times_us;
  double max_err = 0.0;
  long iterations = 0;
  int optimal = 0;
  bool all_ok = true;
  for (const auto& p : seq.problems) {
    if (p.f.size() != n) {
      std::fprintf(stderr, "qp_replay: %s problem %d: size differs from the file's first\n",
                   path.c_str(), p.index);
      all_ok = false;
      continue;
    }
    if (factored_h.size() != p.H.size() || factored_h != p.H) {
      // H changes rarely in an MPC sequence; factoring it is setup, not timed.
      factored_h = p.H;
      const mpc::QpSetupStatus s = solver.setHessian(p.H);
      if (!mpc::succeeded(s)) {
        std::fprintf(stderr, "qp_replay: %s problem %d: setHessian: %s\n", path.c_str(), p.index,
                     mpc::toString(s));
        all_ok = false;
        factored_h.resize(0, 0);
        continue;
      }
    }
    if (opt.warm) {
      warm.setZero();
      for (int i = 0; i + opt.shift < n; ++i) warm(i) = previous(i + opt.shift);
      for (int i = std::max(0, n - opt.shift); i < n; ++i) warm(i) = previous(i);
      warm.tail(warm.size() - n) = previous.tail(previous.size() - n);
    }
    std::vector<double> runs;
    mpc::QpStatus status = mpc::QpStatus::NotRun;
    for (int r = 0; r < opt.repeat; ++r) {
      if (opt.warm) solver.setWarmStart(warm);
      const auto t0 = std::chrono::steady_clock::now();
      status = solver.solve(p.f, p.lb, p.ub, p.A, p.lA, p.uA);
      const auto t1 = std::chrono::steady_clock::now();
      runs.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    }
    times_us.push_back(median(runs));
    iterations += solver.info().iterations;
    previous = solver.activeSet();
    const double err = answerError(p, solver.solution());
    if (status == mpc::QpStatus::Optimal) ++optimal;
    if (status != mpc::QpStatus::Optimal || !(err <= opt.tolerance)) {
      std::fprintf(stderr, "qp_replay: %s problem %d: %s, error %.3g\n", path.c_str(), p.index,
                   mpc::toString(status), err);
      all_ok = false;
    }
    if (status == mpc::QpStatus::Optimal) max_err = std::max(max_err, err);
  }
  const int count = static_cast<int>(seq.problems.size());
  std::printf("qp_replay: %s problems=%d optimal=%d max_err=%.3g median_us=%.3f max_us=%.3f "
              "mean_iter=%.2f\n",
              path.c_str(), count, optimal, max_err, median(times_us),
              times_us.empty() ? 0.0 : *std::max_element(times_us.begin(), times_us.end()),
              count ? static_cast<double>(iterations) / count : 0.0);
  return all_ok;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)name;
      return argv[++i];
    };
    if (arg == "--warm") {
      opt.warm = true;
    } else if (arg == "--shift" || arg == "--repeat" || arg == "--tol") {
      const char* v = value(arg.c_str());
      if (!v) return usage(("missing value for " + arg).c_str());
      char* end = nullptr;
      const double d = std::strtod(v, &end);
      if (*end != '\0' || !(d >= 0)) return usage(("bad value for " + arg).c_str());
      if (arg == "--shift") opt.shift = static_cast<int>(d);
      if (arg == "--repeat") opt.repeat = std::max(1, static_cast<int>(d));
      if (arg == "--tol") opt.tolerance = d;
    } else if (arg == "--help" || arg == "-h") {
      usage("replays .qpseq files");
      return 0;
    } else if (!arg.empty() && arg[0] == '-') {
      return usage(("unknown option " + arg).c_str());
    } else {
      opt.files.push_back(arg);
    }
  }
  if (opt.files.empty()) return usage("no input file");
  bool ok = true;
  for (const auto& f : opt.files) ok = replay(f, opt) && ok;
  return ok ? 0 : 1;
}
