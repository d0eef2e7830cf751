#pragma once

#include <vector>

namespace tevir::eval {

/// Area under the ROC curve of `scores` for telling `positive` samples from the others: the
/// probability that a random positive scores above a random negative, ties counting one half
/// (the Mann-Whitney U statistic over n_pos · n_neg). NaN when either class is empty.
/// Throws InvalidArgument when the sizes differ.
double Auroc(const std::vector<double>& scores, const std::vector<bool>& positive);

/// Spearman rank correlation of x and y (Pearson correlation of their ranks, ties given their
/// mean rank). NaN when fewer than two samples or either side is constant.
/// Throws InvalidArgument when the sizes differ.
double Spearman(const std::vector<double>& x, const std::vector<double>& y);

/// Value-order correlation of one episode's per-step rewards: Spearman(reward_t, t).
double ValueOrderCorrelation(const std::vector<double>& rewards);

/// Mean of the finite values; NaN when there are none.
double FiniteMean(const std::vector<double>& values);

}  // namespace tevir::eval
