#include "core/rti/hybrid.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

void HybridOptions::Check() const {
  GLINT_CHECK_INPUT(ridge.size() <= 50, "hybrid: at most 50 ridge weights");
  for (double r : ridge) GLINT_CHECK_INPUT(r >= 0 && std::isfinite(r), "hybrid: ridge weights must be >= 0");
  GLINT_CHECK_INPUT(!degrees.empty() && degrees.size() <= kHybridMaxDegree, "hybrid: 1 to " << kHybridMaxDegree << " degrees");
  for (int d : degrees)
    GLINT_CHECK_INPUT(d >= 1 && d <= kHybridMaxDegree, "hybrid: degree " << d << " is not in [1, " << kHybridMaxDegree << "]");
  GLINT_CHECK_INPUT(photos_per_term >= 1 && std::isfinite(photos_per_term), "hybrid: photos_per_term must be >= 1");
  GLINT_CHECK_INPUT(choice_radius >= 0 && choice_radius <= 50, "hybrid: choice_radius must be in [0, 50] cells");
  GLINT_CHECK_INPUT(leverage_gate >= 0 && std::isfinite(leverage_gate), "hybrid: leverage_gate must be >= 0");
  GLINT_CHECK_INPUT(refit_base_photos >= 0, "hybrid: refit_base_photos must be >= 0");
  GLINT_CHECK_INPUT(stack_min_photos >= 0, "hybrid: stack_min_photos must be >= 0");
}

double HybridGate(double leverage, double leverage_limit) {
  if (leverage_limit <= 0 || leverage <= leverage_limit) return 1.0;
  const double r = leverage_limit / leverage;
  return r * r;
}

double HybridGate(const HybridCandidate& candidate, const Eigen::Vector3d& light_dir_rti) {
  if (candidate.leverage_limit <= 0) return 1.0;
  const int terms = HybridTerms(candidate.degree);
  const Eigen::VectorXd b = HybridBasis(light_dir_rti, candidate.degree).head(terms);
  return HybridGate(b.dot(candidate.inverse_normal * b), candidate.leverage_limit);
}

int HybridTerms(int degree) { return (degree + 1) * (degree + 2) / 2; }

Eigen::Matrix<double, kHybridMaxTerms, 1> HybridBasis(const Eigen::Vector3d& light_dir_rti, int degree) {
  GLINT_CHECK(degree >= 1 && degree <= kHybridMaxDegree);
  const Eigen::Vector3d l = light_dir_rti.normalized();
  const double u = l.x(), v = l.y();
  Eigen::Matrix<double, kHybridMaxTerms, 1> b = Eigen::Matrix<double, kHybridMaxTerms, 1>::Zero();
  if (degree == 1) {
    b.head<3>() << u, v, 1.0;
    return b;
  }
  b.head<6>() = PtmBasis(l);  // the PTM's order: lu^2, lv^2, lu lv, lu, lv, 1
  int i = 6;
  for (int d = 3; d <= degree; ++d)
    for (int j = d; j >= 0; --j) b(i++) = std::pow(u, j) * std::pow(v, d - j);  // lu^d, lu^(d-1) lv, ... lv^d
  return b;
}

namespace {

// One residual candidate: coefficients = solve * values, LOO residual = (values -
// design * coefficients) / (1 - hat).
struct Candidate {
  HybridCandidate what;
  Eigen::MatrixXd design;      // photos x terms
  Eigen::MatrixXd solve;       // terms x photos
  Eigen::VectorXd hat;         // photos
  Eigen::VectorXd loo_weight;  // photos: the gate at each left-out photo's leverage against the others
  // Row j: the residual's prediction at photo j from the other photos' values (column j
  // 0), b_j^T (B_-j^T B_-j + lambda photos I)^-1 B_-j^T; only for the nested leave-one-out.
  Eigen::MatrixXd loo_smoother;
};

// Fills c->loo_smoother (photos x photos).
void MakeLooSmoother(Candidate* c) {
  const int np = static_cast<int>(c->design.rows()), terms = static_cast<int>(c->design.cols());
  c->loo_smoother = Eigen::MatrixXd::Zero(np, np);
  const Eigen::MatrixXd gram = c->design.transpose() * c->design;
  for (int j = 0; j < np; ++j) {
    const Eigen::VectorXd bj = c->design.row(j).transpose();
    const Eigen::MatrixXd normal = gram - bj * bj.transpose() + c->what.ridge * np * Eigen::MatrixXd::Identity(terms, terms);
    Eigen::RowVectorXd row = normal.ldlt().solve(bj).transpose() * c->design.transpose();
    row(j) = 0;
    c->loo_smoother.row(j) = row;
  }
}

Eigen::MatrixXd Design(const RtiStack& stack, int degree) {
  const int np = stack.NumPhotos(), terms = HybridTerms(degree);
  Eigen::MatrixXd design(np, terms);
  for (int k = 0; k < np; ++k) design.row(k) = HybridBasis(stack.lights[k].dir_rti, degree).head(terms).transpose();
  return design;
}

// Whether the photos' lights determine a residual of this design (and leave one out).
bool Determines(const Eigen::MatrixXd& design) {
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(design);
  const Eigen::VectorXd sv = svd.singularValues();
  return sv(sv.size() - 1) > 1e-6 * sv(0);
}

std::optional<Candidate> MakeCandidate(const Eigen::MatrixXd& design, HybridCandidate what, double leverage_gate) {
  const int np = static_cast<int>(design.rows()), terms = static_cast<int>(design.cols());
  const Eigen::MatrixXd gram = design.transpose() * design;
  const Eigen::MatrixXd normal = gram + what.ridge * np * Eigen::MatrixXd::Identity(terms, terms);
  // The gate's leverage is the unregularised fit's (the same for every ridge weight, so
  // the gate does not favour one): where the lights leave the polynomial undetermined.
  what.inverse_normal = gram.ldlt().solve(Eigen::MatrixXd::Identity(terms, terms));
  what.leverage_limit = leverage_gate * terms / np;
  Candidate c;
  c.what = what;
  c.design = design;
  c.solve = normal.ldlt().solve(design.transpose());
  c.hat = (design * c.solve).diagonal();
  if (!(c.hat.maxCoeff() < 1 - 1e-9)) return std::nullopt;  // a photo's light alone determines it
  const Eigen::VectorXd leverage = (design * what.inverse_normal * design.transpose()).diagonal();
  c.loo_weight.resize(np);
  for (int k = 0; k < np; ++k) {
    if (!(leverage[k] < 1 - 1e-9)) return std::nullopt;
    c.loo_weight[k] = HybridGate(leverage[k] / (1 - leverage[k]), c.what.leverage_limit);
  }
  return c;
}

std::vector<Candidate> MakeCandidates(const RtiStack& stack, const HybridOptions& options) {
  const int np = stack.NumPhotos();
  std::vector<Candidate> out;
  std::vector<std::pair<int, Eigen::MatrixXd>> designs;
  for (int d : options.degrees) {
    // The biquadratic is always tried (FitHybrid's checks guarantee it is determined);
    // other degrees need photos_per_term photos per monomial and determined lights.
    if (d != 2 && np < options.photos_per_term * HybridTerms(d)) continue;
    Eigen::MatrixXd design = Design(stack, d);
    if (d != 2 && !Determines(design)) continue;
    designs.emplace_back(d, std::move(design));
  }
  for (const auto& [d, design] : designs)
    for (double r : options.ridge)
      if (auto c = MakeCandidate(design, {d, r, false, {}, 0}, options.leverage_gate)) out.push_back(std::move(*c));
  if (options.zero_base_candidate)
    for (const auto& [d, design] : designs)
      if (auto c = MakeCandidate(design, {d, 0.0, true, {}, 0}, options.leverage_gate)) out.push_back(std::move(*c));
  return out;
}

// Replaces each vertex's errors by their mean over the grid vertices within `radius`
// cells (a (2 radius + 1)^2 box, cells outside the grid left out of the mean).
void PoolOverNeighbours(const ImageGrid& grid, int radius, std::vector<std::vector<float>>* loo) {
  const cv::Mat inside = GridImage(grid, std::vector<float>(grid.NumVertices(), 1.f));
  const cv::Size box(2 * radius + 1, 2 * radius + 1);
  cv::Mat count;
  cv::boxFilter(inside, count, CV_32F, box, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  for (std::vector<float>& errors : *loo) {
    cv::Mat sum;
    cv::boxFilter(GridImage(grid, errors), sum, CV_32F, box, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
    for (int v = 0; v < grid.NumVertices(); ++v)
      errors[v] = sum.at<float>(grid.Row(v), grid.Col(v)) / std::max(count.at<float>(grid.Row(v), grid.Col(v)), 1.f);
  }
}

}  // namespace

HybridModel FitHybrid(const RtiStack& stack, const ImageGrid& grid,
                      const std::vector<std::vector<Eigen::Vector3d>>& base_display, const HybridOptions& options,
                      const HybridBaseWithout* base_without) {
  options.Check();
  const int np = stack.NumPhotos(), n = grid.NumVertices();
  GLINT_CHECK_INPUT(np >= 7, "hybrid: needs at least 7 photos (got " << np << ")");
  GLINT_CHECK(static_cast<int>(base_display.size()) == np);
  GLINT_CHECK_INPUT(Determines(Design(stack, 2)),
                    "hybrid: the " << np << " light directions do not determine a biquadratic");
  std::vector<Candidate> cands = MakeCandidates(stack, options);
  if (base_without) {
    GLINT_CHECK(static_cast<int>(base_without->size()) == np);
    for (const auto& fold : *base_without) {
      GLINT_CHECK(static_cast<int>(fold.size()) == np);
      for (const auto& photo : fold) GLINT_CHECK(static_cast<int>(photo.size()) == n);
    }
    for (Candidate& c : cands) MakeLooSmoother(&c);
  }
  GLINT_CHECK_INPUT(!cands.empty() || options.ridge.empty(),
                    "hybrid: a photo's light alone determines the residual (leave-one-out undefined)");
  HybridModel m;
  for (const Candidate& c : cands) m.candidates.push_back(c.what);
  const int nc = static_cast<int>(cands.size()) + 1;  // with the base alone, choice 0
  // The photo's display values and photo - base of vertex v, np x 3 each.
  auto values_of = [&](int v, Eigen::MatrixXd* photo, Eigen::MatrixXd* rest) {
    const int cell = grid.cell_of_vertex[v];
    for (int k = 0; k < np; ++k) {
      GLINT_CHECK(base_display[k].size() == static_cast<std::size_t>(n));
      for (int c = 0; c < 3; ++c) {
        (*photo)(k, c) = DisplayFromLinear(stack.rgb[k][cell][c], stack.encoding);
        (*rest)(k, c) = (*photo)(k, c) - std::clamp(base_display[k][v][c], 0.0, 1.0);
      }
    }
  };
  // Candidate i's (0: the base alone) left-out prediction of every photo of vertex v,
  // np x 3 (gated, not clamped).
  auto loo_prediction = [&](int v, int i, const Eigen::MatrixXd& photo, const Eigen::MatrixXd& rest,
                            Eigen::MatrixXd* pred) {
    pred->resize(np, 3);
    if (base_without) {
      // Nested: fold j's base (fitted without photo j) predicts j; each residual is
      // fitted to the other photos' photo - that base.
      Eigen::MatrixXd rest_j(np, 3);
      for (int j = 0; j < np; ++j) {
        const std::vector<std::vector<Eigen::Vector3f>>& fold = (*base_without)[j];
        for (int k = 0; k < np; ++k)
          for (int c = 0; c < 3; ++c) rest_j(k, c) = photo(k, c) - std::clamp(static_cast<double>(fold[k][v][c]), 0.0, 1.0);
        const Eigen::RowVector3d base_j = photo.row(j) - rest_j.row(j);
        if (i == 0) {
          pred->row(j) = base_j;
          continue;
        }
        const Candidate& cd = cands[i - 1];
        const double w = cd.loo_weight[j];
        const Eigen::RowVector3d poly = cd.loo_smoother.row(j) * (cd.what.zero_base ? photo : rest_j);
        pred->row(j) = cd.what.zero_base ? Eigen::RowVector3d(w * poly + (1 - w) * base_j) : Eigen::RowVector3d(base_j + w * poly);
      }
      return;
    }
    const Eigen::MatrixXd base = photo - rest;
    if (i == 0) {
      *pred = base;  // its left-out error is its error
      return;
    }
    // Closed form: the left-out residual of photo k is e_k / (1 - h_kk); the gate blends
    // the left-out polynomial with the base (a zero-base candidate falls back to it too).
    const Candidate& cd = cands[i - 1];
    const Eigen::MatrixXd& values = cd.what.zero_base ? photo : rest;
    const Eigen::MatrixXd fitted = cd.design * (cd.solve * values);
    for (int k = 0; k < np; ++k) {
      const double w = cd.loo_weight[k];
      const Eigen::RowVector3d poly = values.row(k) - (values.row(k) - fitted.row(k)) / (1 - cd.hat[k]);
      pred->row(k) = cd.what.zero_base ? Eigen::RowVector3d(w * poly + (1 - w) * base.row(k))
                                       : Eigen::RowVector3d(base.row(k) + w * poly);
    }
  };
  // Each candidate's leave-one-out squared error per vertex.
  std::vector<std::vector<float>> loo(nc, std::vector<float>(n));
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    Eigen::MatrixXd photo(np, 3), rest(np, 3), pred;
    for (std::size_t v = b; v < e; ++v) {
      values_of(static_cast<int>(v), &photo, &rest);
      for (int i = 0; i < nc; ++i) {
        loo_prediction(static_cast<int>(v), i, photo, rest, &pred);
        loo[i][v] = static_cast<float>((photo - pred).squaredNorm());
      }
    }
  });
  if (options.choice_radius > 0) PoolOverNeighbours(grid, options.choice_radius, &loo);
  m.residual.assign(n, HybridCoefficients::Zero());
  m.ptm_residual.assign(n, HybridCoefficients::Zero());
  m.choice.assign(n, 0);
  m.ptm_choice.assign(n, 0);
  m.blend.assign(n, 0.f);
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    Eigen::MatrixXd photo(np, 3), rest(np, 3), physical, polynomial;
    for (std::size_t v = b; v < e; ++v) {
      int best = 0, best_zero = 0;  // the physical part (0: the base alone), the zero-base one (0: none)
      for (int c = 1; c < nc; ++c) {
        if (cands[c - 1].what.zero_base) {
          if (best_zero == 0 || loo[c][v] < loo[best_zero][v]) best_zero = c;
        } else if (loo[c][v] < loo[best][v]) {
          best = c;
        }
      }
      values_of(static_cast<int>(v), &photo, &rest);
      m.choice[v] = static_cast<uint8_t>(best);
      if (best > 0) m.residual[v].topRows(cands[best - 1].solve.rows()) = (cands[best - 1].solve * rest).cast<float>();
      if (best_zero == 0) continue;
      m.ptm_choice[v] = static_cast<uint8_t>(best_zero);
      m.ptm_residual[v].topRows(cands[best_zero - 1].solve.rows()) = (cands[best_zero - 1].solve * photo).cast<float>();
      if (np < options.stack_min_photos) {
        m.blend[v] = 1.f;  // too few photos to trust a vertex's own choice: the gated polynomial
        continue;
      }
      if (!options.blend) {
        m.blend[v] = loo[best_zero][v] < loo[best][v] ? 1.f : 0.f;
        continue;
      }
      // The weight of the two left-out predictions' convex combination with the least
      // left-out error: <photo - A, Z - A> / |Z - A|^2, clamped to [0, 1].
      loo_prediction(static_cast<int>(v), best, photo, rest, &physical);
      loo_prediction(static_cast<int>(v), best_zero, photo, rest, &polynomial);
      const Eigen::MatrixXd apart = polynomial - physical;
      const double norm = apart.squaredNorm();
      m.blend[v] = norm > 1e-20 ? static_cast<float>(std::clamp((photo - physical).cwiseProduct(apart).sum() / norm, 0.0, 1.0))
                                : 0.f;
    }
  });
  return m;
}

Eigen::Vector3d EvaluateHybrid(const HybridModel& model, int v, const Eigen::Vector3d& light_dir_rti,
                               const Eigen::Vector3d& base_display) {
  const Eigen::Vector3d base = base_display.cwiseMax(0.0).cwiseMin(1.0);
  Eigen::Vector3d physical = base, polynomial = base;
  if (const int c = model.choice[v]; c > 0) {
    const HybridCandidate& cd = model.candidates[c - 1];
    const Eigen::Vector3d r =
        (HybridBasis(light_dir_rti, cd.degree).transpose() * model.residual[v].cast<double>()).transpose();
    physical = base + HybridGate(cd, light_dir_rti) * r;
  }
  const double alpha = model.blend[v];
  if (const int c = model.ptm_choice[v]; c > 0 && alpha > 0) {
    const HybridCandidate& cd = model.candidates[c - 1];
    const Eigen::Vector3d p =
        (HybridBasis(light_dir_rti, cd.degree).transpose() * model.ptm_residual[v].cast<double>()).transpose();
    const double w = HybridGate(cd, light_dir_rti);
    polynomial = w * p + (1 - w) * base;
  }
  return ((1 - alpha) * physical + alpha * polynomial).cwiseMax(0.0).cwiseMin(1.0);
}

}  // namespace glint
