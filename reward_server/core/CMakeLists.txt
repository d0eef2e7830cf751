# The TeViR reward itself: standard library and Eigen only.
add_library(tevir_core STATIC
  episode_metrics.cc
  episode_reward.cc
  key_frames.cc
  multi_view.cc
  phase_projection.cc
  projection.cc
  similarity.cc)
target_link_libraries(tevir_core PUBLIC Eigen3::Eigen)
tevir_warnings(tevir_core)
