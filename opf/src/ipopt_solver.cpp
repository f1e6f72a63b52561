// Thin Ipopt adapter: copies the numbers of an OpfProblem into Ipopt's TNLP
// interface. Ipopt headers stay in this file.
#include "vvc/opf/ipopt_solver.h"

#include <IpoptConfig.h>

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <random>
#include <sstream>

#include "vvc/core/error.h"
#include "vvc/opf/multiphase_opf.h"

namespace vvc::opf {
namespace {

using Ipopt::Index;
using Ipopt::Number;

// Process-wide lock of every Ipopt call (sequential MUMPS is not thread-safe).
std::mutex& IpoptMutex() {
  static std::mutex mutex;
  return mutex;
}

const char* StatusText(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception:
      return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown:
      return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory:
      return "Insufficient_Memory";
    case Ipopt::Internal_Error:
      return "Internal_Error";
  }
  return "Unknown_Ipopt_Status";
}

OpfStatus MapStatus(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level:
      return OpfStatus::kOptimal;
    case Ipopt::Infeasible_Problem_Detected:
      return OpfStatus::kInfeasible;
    default:
      return OpfStatus::kFailed;
  }
}

bool AllFinite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

// The TNLP: only copies numbers between Ipopt and the formulation.
class OpfTnlp : public Ipopt::TNLP {
 public:
  explicit OpfTnlp(const OpfProblem* opf) : opf_(opf) {}

  void SetProblem(const OpfProblem* opf, const OpfWarmStart* start) {
    opf_ = opf;
    start_ = start;
    iterations_ = 0;
    have_solution_ = false;
  }
  const OpfWarmStart& solution() const { return solution_; }
  bool have_solution() const { return have_solution_; }
  int iterations() const { return iterations_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = opf_->NumVariables();
    m = opf_->NumConstraints();
    nnz_jac_g = opf_->NumJacobianNonzeros();
    nnz_h_lag = opf_->NumHessianNonzeros();
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    std::copy_n(opf_->VariableLower().data(), n, x_l);
    std::copy_n(opf_->VariableUpper().data(), n, x_u);
    std::copy_n(opf_->ConstraintLower().data(), m, g_l);
    std::copy_n(opf_->ConstraintUpper().data(), m, g_u);
    return true;
  }

  bool get_constraints_linearity(Index m, LinearityType* types) override {
    for (Index j = 0; j < m; ++j) types[j] = opf_->IsLinearConstraint(j) ? LINEAR : NON_LINEAR;
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U, Index m,
                          bool init_lambda, Number* lambda) override {
    const bool warm = start_ != nullptr && static_cast<Index>(start_->x.size()) == n;
    if (init_x) {
      if (warm) {
        std::copy_n(start_->x.data(), n, x);
      } else {
        const std::vector<double> x0 = opf_->StartingPoint();
        std::copy_n(x0.data(), n, x);
      }
    }
    if (init_z || init_lambda) {
      // Only asked for with warm_start_init_point, which is set only with a
      // complete primal-dual start.
      if (!warm || static_cast<Index>(start_->lambda.size()) != m ||
          static_cast<Index>(start_->z_lower.size()) != n ||
          static_cast<Index>(start_->z_upper.size()) != n) {
        return false;
      }
      if (init_z) {
        std::copy_n(start_->z_lower.data(), n, z_L);
        std::copy_n(start_->z_upper.data(), n, z_U);
      }
      if (init_lambda) std::copy_n(start_->lambda.data(), m, lambda);
    }
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    obj_value = opf_->Objective(x);
    return std::isfinite(obj_value);
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    opf_->Gradient(x, grad_f);
    return true;
  }

  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    opf_->Constraints(x, g);
    return AllFinite(g, m);
  }

  bool eval_jac_g(Index n, const Number* x, bool, Index m, Index nele_jac, Index* i_row, Index* j_col,
                  Number* values) override {
    if (values == nullptr) {
      std::copy_n(opf_->JacobianRows().data(), nele_jac, i_row);
      std::copy_n(opf_->JacobianCols().data(), nele_jac, j_col);
      return true;
    }
    opf_->JacobianValues(x, values);
    return AllFinite(values, nele_jac);
  }

  bool eval_h(Index n, const Number* x, bool, Number obj_factor, Index m, const Number* lambda, bool,
              Index nele_hess, Index* i_row, Index* j_col, Number* values) override {
    if (values == nullptr) {
      std::copy_n(opf_->HessianRows().data(), nele_hess, i_row);
      std::copy_n(opf_->HessianCols().data(), nele_hess, j_col);
      return true;
    }
    opf_->HessianValues(x, obj_factor, lambda, values);
    return AllFinite(values, nele_hess);
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number, Number, Number,
                             Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L, const Number* z_U,
                         Index m, const Number*, const Number* lambda, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    if (x == nullptr) return;
    solution_.x.assign(x, x + n);
    solution_.z_lower.assign(z_L, z_L + n);
    solution_.z_upper.assign(z_U, z_U + n);
    solution_.lambda.assign(lambda, lambda + m);
    have_solution_ = true;
  }

 private:
  const OpfProblem* opf_ = nullptr;
  const OpfWarmStart* start_ = nullptr;
  OpfWarmStart solution_;
  bool have_solution_ = false;
  int iterations_ = 0;
};

// How an Ipopt run starts.
enum class Attempt {
  kHot,     // previous primal-dual point, tiny barrier parameter, capped iterations
  kPrimal,  // previous primal point only, Ipopt's default initialisation of the rest
  kCold,    // the formulation's StartingPoint()
};

// Warm ("hot") start: the previous optimum is nearly complementary, so its
// barrier parameter starts at the final value for this tolerance (Ipopt's
// monotone rule never takes mu below tol / 10), which saves the barrier
// updates, and it is pushed only a little into the interior (3e-4: variables
// that sit at a bound but must leave it at this step can still move; 1e-9
// costs ieee118 ~20 % more iterations, 1e-2 costs ieee33 ~20 %). About 3
// iterations a step. When the active set changes much between steps (the
// evening peak of ieee118), a hot start can creep along the boundary for up to
// ~100 iterations, where a start from the previous primal point alone needs
// ~15: hot attempts are cut at kWarmMaxIterations and then repeated that way.
constexpr double kWarmBoundPush = 3e-4;
double WarmMuInit(double tolerance) { return std::max(tolerance / 10.0, 1e-11); }
constexpr int kWarmMaxIterations = 15;
constexpr double kPrimalMuInit = 1e-4;

// Creates an application with the fixed options. Caller holds the lock.
Ipopt::SmartPtr<Ipopt::IpoptApplication> MakeApplication(const OpfOptions& options) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new Ipopt::IpoptApplication(/*create_console_out=*/true);
  Ipopt::OptionsList& o = *app->Options();
  o.SetIntegerValue("print_level", options.print_level);
  o.SetStringValue("sb", "yes");
  o.SetNumericValue("tol", options.tolerance);
  o.SetIntegerValue("max_iter", options.max_iterations);
  o.SetNumericValue("nlp_lower_bound_inf", -0.5 * OpfProblem::kInfinity);
  o.SetNumericValue("nlp_upper_bound_inf", 0.5 * OpfProblem::kInfinity);
  if (options.mode == VoltageMode::kSoft) o.SetStringValue("jac_d_constant", "yes");
  // Speed on these small KKT systems, where MUMPS's fixed cost per call
  // dominates (see docs/BENCHMARKS.md): no MC64 permutation in the analysis
  // (done once per solve) and no iterative-refinement solve unless the
  // relative residual of a step exceeds 1e-7 (Ipopt's default 1e-10 cost
  // one extra solve in two; the KKT tolerance still decides convergence).
  o.SetIntegerValue("mumps_permuting_scaling", 0);
  o.SetIntegerValue("min_refinement_steps", 0);
  o.SetNumericValue("residual_ratio_max", 1e-7);
  // MUMPS's ordering fixed to AMF (2), the one its automatic choice (7) takes
  // on the paper's feeders. On larger KKT systems (about 1,000 buses) the
  // automatic choice is Scotch 7, which starts threads in every analysis and
  // keeps a random state across calls: the same step then solved differently
  // depending on what the process had solved before (cache files not
  // identical run to run, nor between 1 and 2 MPI ranks), and two processes
  // fought over the cores (docs/BENCHMARKS.md, "Large feeders").
  o.SetIntegerValue("mumps_pivot_order", 2);
  // Initialize("") reads no options file (Initialize() would read ./ipopt.opt).
  if (app->Initialize("") != Ipopt::Solve_Succeeded) return nullptr;
  return app;
}

bool Fits(const OpfWarmStart* start, const OpfProblem& opf) {
  return start != nullptr && static_cast<int>(start->x.size()) == opf.NumVariables() &&
         static_cast<int>(start->lambda.size()) == opf.NumConstraints() &&
         static_cast<int>(start->z_lower.size()) == opf.NumVariables() &&
         static_cast<int>(start->z_upper.size()) == opf.NumVariables();
}

// One Ipopt run. Caller holds the lock.
void RunIpopt(Ipopt::IpoptApplication& app, OpfTnlp& tnlp, const OpfProblem& opf, const OpfWarmStart* start,
              Attempt attempt, bool reoptimize, OpfSummary& out) {
  if (!Fits(start, opf)) attempt = Attempt::kCold;
  Ipopt::OptionsList& o = *app.Options();
  if (attempt == Attempt::kHot) {
    o.SetStringValue("warm_start_init_point", "yes");
    o.SetNumericValue("warm_start_bound_push", kWarmBoundPush);
    o.SetNumericValue("warm_start_bound_frac", kWarmBoundPush);
    o.SetNumericValue("warm_start_slack_bound_push", kWarmBoundPush);
    o.SetNumericValue("warm_start_slack_bound_frac", kWarmBoundPush);
    o.SetNumericValue("warm_start_mult_bound_push", kWarmBoundPush);
    o.SetNumericValue("mu_init", WarmMuInit(opf.options().tolerance));
    o.SetIntegerValue("max_iter", std::min(opf.options().max_iterations, kWarmMaxIterations));
  } else {
    o.SetStringValue("warm_start_init_point", "no");
    o.SetNumericValue("mu_init", attempt == Attempt::kPrimal ? kPrimalMuInit : 0.1);
    o.SetIntegerValue("max_iter", opf.options().max_iterations);
  }
  tnlp.SetProblem(&opf, attempt == Attempt::kCold ? nullptr : start);
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp_ptr = &tnlp;
  const auto t0 = std::chrono::steady_clock::now();
  const Ipopt::ApplicationReturnStatus status =
      reoptimize ? app.ReOptimizeTNLP(tnlp_ptr) : app.OptimizeTNLP(tnlp_ptr);
  const auto t1 = std::chrono::steady_clock::now();
  out = OpfSummary{};
  out.solve_seconds = std::chrono::duration<double>(t1 - t0).count();
  out.status = MapStatus(status);
  out.message = StatusText(status);
  out.warm_started = attempt != Attempt::kCold;
  out.iterations = tnlp.iterations();
  if (tnlp.have_solution()) {
    out.point = tnlp.solution();
    opf.Describe(out.point.x.data(), out);
  } else {
    out.status = out.status == OpfStatus::kOptimal ? OpfStatus::kFailed : out.status;
    const std::vector<double> x0 = opf.StartingPoint();
    opf.Describe(x0.data(), out);
  }
}

// A hot attempt (if `start` fits) and, if it does not end optimal, a second
// attempt from the previous primal point; the returned summary adds up the
// iterations and time of both.
void SolveWithRetry(Ipopt::IpoptApplication& app, OpfTnlp& tnlp, const OpfProblem& opf,
                    const OpfWarmStart* start, bool reoptimize, OpfSummary& out) {
  RunIpopt(app, tnlp, opf, start, Attempt::kHot, reoptimize, out);
  if (out.warm_started && !out.optimal()) {
    const int first_iterations = out.iterations;
    const double first_seconds = out.solve_seconds;
    RunIpopt(app, tnlp, opf, start, Attempt::kPrimal, /*reoptimize=*/true, out);
    out.iterations += first_iterations;
    out.solve_seconds += first_seconds;
  }
}

}  // namespace

struct OpfSolver::Impl {
  OpfOptions options;
  std::unique_ptr<OpfProblem> opf;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<OpfTnlp> tnlp;
  bool solved_once = false;  // the application has seen this structure
  OpfWarmStart last;         // last optimal point (empty: start cold)
  OpfSummary summary;

  ~Impl() {
    std::lock_guard<std::mutex> lock(IpoptMutex());
    tnlp = nullptr;
    app = nullptr;
  }
};

OpfSolver::OpfSolver(const OpfOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Validate();
  impl_->options = options;
}

OpfSolver::~OpfSolver() = default;
OpfSolver::OpfSolver(OpfSolver&&) noexcept = default;
OpfSolver& OpfSolver::operator=(OpfSolver&&) noexcept = default;

const OpfOptions& OpfSolver::options() const { return impl_->options; }

void OpfSolver::ResetWarmStart() { impl_->last = OpfWarmStart{}; }

const OpfSummary& OpfSolver::Solve(const grid::Network& network) {
  Impl& m = *impl_;
  if (m.opf && m.opf->SameStructure(network)) {
    m.opf->UpdateInjections(network);
  } else {
    m.opf = MakeOpfProblem(network, m.options);
    m.last = OpfWarmStart{};
    std::lock_guard<std::mutex> lock(IpoptMutex());
    m.tnlp = nullptr;
    m.app = MakeApplication(m.options);
    m.tnlp = new OpfTnlp(m.opf.get());
    m.solved_once = false;
  }
  std::lock_guard<std::mutex> lock(IpoptMutex());
  if (IsNull(m.app)) {
    m.summary = OpfSummary{};
    m.summary.message = "Ipopt_Initialize_Failed";
    return m.summary;
  }
  const bool warm = m.options.warm_start && !m.last.empty();
  SolveWithRetry(*m.app, *m.tnlp, *m.opf, warm ? &m.last : nullptr, m.solved_once, m.summary);
  m.solved_once = true;
  if (m.summary.optimal()) {
    m.last = m.summary.point;
  } else {
    m.last = OpfWarmStart{};
  }
  return m.summary;
}

OpfSummary SolveOpf(const grid::Network& network, const OpfOptions& options, const OpfWarmStart* start) {
  const std::unique_ptr<OpfProblem> problem = MakeOpfProblem(network, options);
  const OpfProblem& opf = *problem;
  std::lock_guard<std::mutex> lock(IpoptMutex());
  OpfSummary summary;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = MakeApplication(options);
  if (IsNull(app)) {
    summary.message = "Ipopt_Initialize_Failed";
    return summary;
  }
  Ipopt::SmartPtr<OpfTnlp> tnlp = new OpfTnlp(&opf);
  SolveWithRetry(*app, *tnlp, opf, start, /*reoptimize=*/false, summary);
  tnlp = nullptr;
  app = nullptr;
  return summary;
}

int RunDerivativeCheck(const grid::Network& network, const OpfOptions& options, std::string* log) {
  const std::unique_ptr<OpfProblem> problem = MakeOpfProblem(network, options);
  const OpfProblem& opf = *problem;
  OpfWarmStart start;
  start.x = opf.PerturbedPoint(/*seed=*/12345);
  std::lock_guard<std::mutex> lock(IpoptMutex());
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = MakeApplication(options);
  if (IsNull(app)) return -1;
  std::ostringstream out;
  Ipopt::SmartPtr<Ipopt::Journal> journal = new Ipopt::StreamJournal("vvc_check", Ipopt::J_ITERSUMMARY);
  static_cast<Ipopt::StreamJournal*>(GetRawPtr(journal))->SetOutputStream(&out);
  app->Jnlst()->AddJournal(journal);
  Ipopt::OptionsList& o = *app->Options();
  o.SetStringValue("derivative_test", "second-order");
  o.SetNumericValue("derivative_test_perturbation", 1e-7);
  o.SetNumericValue("point_perturbation_radius", 0.0);
  o.SetIntegerValue("max_iter", 0);
  Ipopt::SmartPtr<OpfTnlp> tnlp = new OpfTnlp(&opf);
  tnlp->SetProblem(&opf, &start);
  // x only: the checker needs no multipliers.
  o.SetStringValue("warm_start_init_point", "no");
  app->OptimizeTNLP(GetRawPtr(tnlp));
  tnlp = nullptr;
  app = nullptr;
  const std::string text = out.str();
  if (log != nullptr) *log = text;
  if (text.find("No errors detected by derivative checker") != std::string::npos) return 0;
  const std::string marker = "Derivative checker detected ";
  const auto pos = text.find(marker);
  if (pos == std::string::npos) return -1;
  return std::atoi(text.c_str() + pos + marker.size());
}

std::unique_ptr<OpfProblem> MakeOpfProblem(const grid::Network& network, const OpfOptions& options) {
  if (network.IsThreePhase()) return std::make_unique<MultiphaseOpf>(network, options);
  return std::make_unique<LossMinOpf>(network, options);
}

std::string IpoptVersion() { return std::string("ipopt ") + IPOPT_VERSION + " (MUMPS)"; }

}  // namespace vvc::opf
