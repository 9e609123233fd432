// PCA fill: Gloersen & Federolf 2016 ("PredictMissingMarkers"), reconstruction strategy R2.
//
// Per gapped marker i: subtract the per-frame mean of the gap-free markers; keep i, every gap-free
// marker and the gapped markers that are near i (mean distance <= threshold x mean distance to all
// markers) and valid wherever i is to be filled; normalise the frames where all of them are valid
// (mean, population std, times the weights exp(-d^2 / 2 sigma^2), i's own weight 0.02); take the
// principal components of those frames with and without i's columns, keep components up to 99 % of
// the singular values' cumulative sum, and reconstruct i's columns as X0 PC0 T PC^T with T = PC^T PC0.
//
// The principal components come from the symmetric eigen-decomposition of the normalised Gram matrix
// (its eigenvectors are the right singular vectors, its eigenvalues the squared singular values):
// a D x D problem (D = 3 x kept markers) instead of an SVD of every complete frame. The raw
// covariance of a set of kept markers is computed once and shared by every gapped marker whose kept
// set is the same (the weights, which depend on i, are applied to it afterwards).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>

#include "fill/fill_internal.h"

namespace kinrepair::fill_internal {
namespace {

struct Moments {
  int frames = 0;          // complete frames: every kept marker valid
  Eigen::RowVectorXd mean;  // per column (3 per kept marker)
  Eigen::RowVectorXd stdev; // population, 1 where 0
  Eigen::MatrixXd scatter;  // (X - mean)^T (X - mean)
};

// Number of leading singular values whose cumulative sum reaches `share` of their total.
int components_for(const Eigen::VectorXd& sv_descending, double share) {
  const double total = sv_descending.sum();
  double sum = 0;
  for (int k = 0; k < sv_descending.size(); ++k) {
    sum += sv_descending(k);
    if (sum >= share * total) return k + 1;
  }
  return static_cast<int>(sv_descending.size());
}

// Principal axes of a symmetric positive semi-definite Gram matrix, strongest first, and the
// matching singular values sqrt(eigenvalue).
void principal_axes(const Eigen::MatrixXd& gram, Eigen::MatrixXd& axes, Eigen::VectorXd& sv) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(gram);
  axes = es.eigenvectors().rowwise().reverse();
  sv = es.eigenvalues().reverse().cwiseMax(0.0).cwiseSqrt();
}

}  // namespace

std::vector<GapResult> fill_pca(const MarkerTake& take, const std::vector<GapJob>& jobs, const FillOptions& options) {
  const int n = take.num_frames(), markers = take.num_markers();
  std::vector<GapResult> results(jobs.size());

  std::vector<int> missing(markers, 0);
  for (int m = 0; m < markers; ++m) missing[m] = take.missing_frames(m);
  // Per-frame mean of the gap-free markers: a frame moving with the subject (zero when none is gap-free).
  std::vector<int> gap_free;
  for (int m = 0; m < markers; ++m)
    if (missing[m] == 0) gap_free.push_back(m);
  std::vector<Eigen::Vector3d> centre(n, Eigen::Vector3d::Zero());
  if (!gap_free.empty())
    for (int f = 0; f < n; ++f) {
      for (int m : gap_free) centre[f] += take.position(f, m);
      centre[f] /= static_cast<double>(gap_free.size());
    }

  // Jobs per target marker, in marker order.
  std::map<int, std::vector<std::size_t>> by_marker;
  for (std::size_t k = 0; k < jobs.size(); ++k) by_marker[jobs[k].marker].push_back(k);
  std::map<std::vector<int>, Moments> cache;

  for (const auto& entry : by_marker) {
    // Not a structured binding: clang 14 cannot capture those in the lambda below.
    const int i = entry.first;
    const std::vector<std::size_t>& job_ids = entry.second;
    auto fail = [&](const std::string& why) {
      for (std::size_t k : job_ids) results[k].why_not = why;
    };
    std::vector<int> fill_frames;
    for (std::size_t k : job_ids)
      for (int f = jobs[k].first; f <= jobs[k].last; ++f) fill_frames.push_back(f);

    // Mean distance from i to every marker over the frames where both are valid (NaN: never together).
    std::vector<double> dist(markers, std::nan(""));
    double dist_sum = 0;
    int dist_count = 0;
    for (int j = 0; j < markers; ++j) {
      double sum = 0;
      int count = 0;
      for (int f = 0; f < n; ++f)
        if (take.valid(f, i) && take.valid(f, j)) {
          sum += (take.position(f, i) - take.position(f, j)).norm();
          ++count;
        }
      if (count == 0) continue;
      dist[j] = sum / count;
      dist_sum += dist[j];
      ++dist_count;
    }
    const double threshold = options.pca_distal_threshold * (dist_count > 0 ? dist_sum / dist_count : 0.0);

    // Kept markers: i, the gap-free ones, and the near gapped ones valid over all of i's fill frames.
    std::vector<int> kept;
    for (int j = 0; j < markers; ++j) {
      bool keep = j == i || missing[j] == 0;
      if (!keep && missing[j] < n && !std::isnan(dist[j]) && dist[j] <= threshold) {
        keep = true;
        for (int f : fill_frames)
          if (!take.valid(f, j)) {
            keep = false;
            break;
          }
      }
      if (keep) kept.push_back(j);
    }
    if (kept.size() < 2) {
      fail("pca: no other marker is valid over the gap");
      continue;
    }
    const int dims = 3 * static_cast<int>(kept.size());
    const int self = static_cast<int>(std::find(kept.begin(), kept.end(), i) - kept.begin());

    auto it = cache.find(kept);
    if (it == cache.end()) {
      std::vector<int> complete;
      for (int f = 0; f < n; ++f) {
        bool all = true;
        for (int j : kept) all = all && take.valid(f, j);
        if (all) complete.push_back(f);
      }
      Moments mo;
      mo.frames = static_cast<int>(complete.size());
      if (mo.frames > 0) {
        Eigen::MatrixXd x(mo.frames, dims);
        for (int r = 0; r < mo.frames; ++r)
          for (std::size_t c = 0; c < kept.size(); ++c)
            x.row(r).segment<3>(3 * c) = (take.position(complete[r], kept[c]) - centre[complete[r]]).transpose();
        mo.mean = x.colwise().mean();
        x.rowwise() -= mo.mean;
        mo.scatter = x.transpose() * x;
        mo.stdev = (mo.scatter.diagonal().transpose() / mo.frames).cwiseSqrt();
        for (int c = 0; c < dims; ++c)
          if (!(mo.stdev(c) > 1e-12)) mo.stdev(c) = 1.0;  // constant column: stays zero when normalised
      }
      it = cache.emplace(kept, std::move(mo)).first;
    }
    const Moments& mo = it->second;
    if (mo.frames < options.pca_min_complete_frames) {
      fail("pca: only " + std::to_string(mo.frames) + " frames have the marker and the " +
           std::to_string(kept.size() - 1) + " markers kept for it all valid (need " +
           std::to_string(options.pca_min_complete_frames) + ")");
      continue;
    }

    // Column scale = weight / std, so that normalised = (x - mean) * scale.
    Eigen::RowVectorXd scale(dims);
    for (std::size_t c = 0; c < kept.size(); ++c) {
      const double d = dist[kept[c]];
      const double w = kept[c] == i ? options.pca_missing_weight
                                    : std::exp(-d * d / (2 * options.pca_weight_scale * options.pca_weight_scale));
      scale.segment<3>(3 * c) = w / mo.stdev.segment<3>(3 * c).array();
    }
    const Eigen::MatrixXd gram = mo.scatter.cwiseProduct(scale.transpose() * scale);
    std::vector<int> others;  // columns without i's
    for (int c = 0; c < dims; ++c)
      if (c / 3 != self) others.push_back(c);

    Eigen::MatrixXd pc, pc0_part;
    Eigen::VectorXd sv, sv0;
    principal_axes(gram, pc, sv);
    principal_axes(gram(others, others), pc0_part, sv0);
    const int k = std::clamp(std::max(components_for(sv, options.pca_min_cumulative_sv),
                                      components_for(sv0, options.pca_min_cumulative_sv)),
                             1, dims - 3);
    Eigen::MatrixXd pc0 = Eigen::MatrixXd::Zero(dims, k);  // the zeroed columns' axes, i's rows 0
    pc0(others, Eigen::all) = pc0_part.leftCols(k);
    const Eigen::MatrixXd pck = pc.leftCols(k);
    // X0 PC0 T PC^T with T = PC^T PC0 (as published) depends on the signs the decomposition gives
    // the axes (through T's off-diagonal terms): pair each axis of PC0 with the same-signed axis of PC
    // (T's diagonal >= 0) so that the result is the same whatever solver computed them.
    for (int a = 0; a < k; ++a)
      if (pck.col(a).dot(pc0.col(a)) < 0) pc0.col(a) *= -1;
    const Eigen::MatrixXd t = pck.transpose() * pc0;
    // Only i's three columns of X0 PC0 T PC^T are needed.
    const Eigen::MatrixXd to_self = pc0 * t * pck.middleRows(3 * self, 3).transpose();  // dims x 3

    Eigen::RowVectorXd z(dims);
    for (std::size_t k2 : job_ids) {
      GapResult& r = results[k2];
      r.positions.reserve(jobs[k2].length());
      for (int f = jobs[k2].first; f <= jobs[k2].last; ++f) {
        for (std::size_t c = 0; c < kept.size(); ++c)
          z.segment<3>(3 * c) = static_cast<int>(c) == self
                                    ? Eigen::RowVector3d::Zero()
                                    : Eigen::RowVector3d((take.position(f, kept[c]) - centre[f]).transpose() -
                                                         mo.mean.segment<3>(3 * c));
        z = z.cwiseProduct(scale);
        const Eigen::RowVector3d rec = z * to_self;
        r.positions.push_back((mo.mean.segment<3>(3 * self) + rec.cwiseQuotient(scale.segment<3>(3 * self))).transpose() +
                              centre[f]);
      }
      r.filled = true;
    }
  }
  return results;
}

}  // namespace kinrepair::fill_internal
