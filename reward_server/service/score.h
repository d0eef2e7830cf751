#pragma once

#include <nlohmann/json.hpp>

namespace tevir {

/// Offline scoring (`tevir-server score FILE`): computes the TeViR reward of a trajectory of
/// precomputed embeddings against a plan of embeddings, with no encoder and no DDS.
///
/// Input: {"params": {"theta", "theta_frames", "alpha", "weights": {view: w, ...}, "use_sparse",
///                    "centred", "unlock_ahead", "success_theta",
///                    "progress_between", "between_from": "plan" | "reached",
///                    "progress_from": "argmax" | "pointer",
///                    "dist_to": "argmax" | "farthest"},
///         "plan": [{view: [floats], ...} x H], "trajectory": [{view: [floats], ..., "sparse"}]}
/// Output: one object per step {"step", "dist", "prog", "expl", "total", "h_star", "m"} with m
/// the progress pointer M_t before the step's update; expl is 0 (no exploration term offline).
/// View names are free; every plan frame and step must carry the views of params.weights
/// (or, without weights, those of the first plan frame, weighted 1). Throws InvalidArgument
/// with the path of the offending element (e.g. "trajectory[3].top: zero vector").
nlohmann::json ScoreTrajectory(const nlohmann::json& input);

}  // namespace tevir
