#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "reward_server/model/bundle.h"

namespace tevir {

// A bundle of freshly initialised small models (no training needed to test the format).
inline std::shared_ptr<ModelBundle> MakeSmallBundle() {
  VqConfig vq;
  vq.channels = 8;
  vq.latent_channels = 4;
  vq.codebook_size = 16;
  auto encoder = std::make_shared<VqAutoencoder>(vq, 1);
  TextEncoderConfig tc;
  tc.word_dim = 8;
  tc.hidden = 8;
  tc.dim = 6;
  tc.classes = 2;
  auto text = std::make_shared<LearnedTextEncoder>(
      WordTokenizer::Build({"Open a drawer.", "Press a button."}), tc, 2);
  VideoUnetConfig u;
  u.views = 3;
  u.latent_channels = 4;
  u.grid = 8;
  u.frames = 7;
  u.base_channels = 8;
  u.text_dim = 6;
  u.heads = 2;
  DiffusionConfig d;
  d.train_timesteps = 50;
  auto video = std::make_shared<VideoDiffusion>(u, d, 3);
  std::map<std::string, std::vector<MultiViewLatent>> mean;
  for (const std::string task : {"drawer-open", "button-press"}) {
    mean[task].assign(8, MultiViewLatent(3, Eigen::VectorXf::Constant(256, 0.5f)));
  }
  nlohmann::json manifest;
  manifest["name"] = "test";
  manifest["sampler"] = {{"ddim_steps", 3}, {"guidance", 1.0}};
  manifest["tasks"]["drawer-open"] = {{"text", "Open a drawer."}};
  return std::make_shared<ModelBundle>(
      manifest, std::vector<std::string>{"left", "top", "close"}, encoder,
      std::vector<float>(4, 0.1f), std::vector<float>(4, 2.0f), text,
      std::vector<std::string>{"drawer-open", "button-press"}, video, mean);
}

}  // namespace tevir
