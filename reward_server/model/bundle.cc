#include "reward_server/model/bundle.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "base/check.h"

namespace tevir {
namespace fs = std::filesystem;
namespace {

constexpr const char* kFormat = "tevir-bundle";

// A manifest value at `key` of `section`, with a message that names them.
template <typename T>
T Get(const nlohmann::json& section, const std::string& name, const std::string& key) {
  TEVIR_THROW_UNLESS(section.is_object() && section.contains(key), "manifest: '", name,
                     "' has no '", key, "'");
  try {
    return section.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    TEVIR_THROW_UNLESS(false, "manifest: '", name, ".", key, "' has the wrong type");
  }
  return T{};
}

const nlohmann::json& Section(const nlohmann::json& m, const std::string& name) {
  TEVIR_THROW_UNLESS(m.contains(name) && m.at(name).is_object(), "manifest: no '", name,
                     "' section");
  return m.at(name);
}

// Throws unless the manifest's `key` of `name` equals what the weight file holds.
void Agree(const nlohmann::json& section, const std::string& name, const std::string& key,
           int64_t actual, const std::string& file) {
  const auto expected = Get<int64_t>(section, name, key);
  TEVIR_THROW_UNLESS(expected == actual, "bundle: ", file, " has ", key, " = ", actual,
                     " but the manifest says ", name, ".", key, " = ", expected);
}

std::string FileOf(const std::string& dir, const nlohmann::json& section, const std::string& name) {
  const std::string file = Get<std::string>(section, name, "file");
  TEVIR_THROW_UNLESS(file.find('/') == std::string::npos && file.find("..") == std::string::npos,
                     "manifest: ", name, ".file must be a file name in the bundle, got '", file,
                     "'");
  const std::string path = (fs::path(dir) / file).string();
  TEVIR_THROW_UNLESS(fs::exists(path), "bundle '", dir, "': ", name, " file '", file,
                     "' is missing");
  return path;
}

}  // namespace

ModelBundle::ModelBundle(nlohmann::json manifest, std::vector<std::string> views,
                         std::shared_ptr<const VqAutoencoder> encoder,
                         std::vector<float> latent_mean, std::vector<float> latent_std,
                         std::shared_ptr<const LearnedTextEncoder> text,
                         std::vector<std::string> text_classes,
                         std::shared_ptr<const VideoDiffusion> video,
                         std::map<std::string, std::vector<MultiViewLatent>> mean_expert)
    : manifest_(std::move(manifest)),
      views_(std::move(views)),
      encoder_(std::move(encoder)),
      latent_mean_(std::move(latent_mean)),
      latent_std_(std::move(latent_std)),
      text_(std::move(text)),
      text_classes_(std::move(text_classes)),
      video_(std::move(video)),
      mean_expert_(std::move(mean_expert)) {
  TEVIR_THROW_UNLESS(encoder_ && text_ && video_, "a bundle needs all three models");
  const VqConfig& e = encoder_->config();
  const VideoUnetConfig& u = video_->unet_config();
  TEVIR_THROW_UNLESS(static_cast<int>(latent_mean_.size()) == e.latent_channels &&
                         latent_std_.size() == latent_mean_.size(),
                     "latent statistics need one mean and std per latent channel");
  TEVIR_THROW_UNLESS(u.views == static_cast<int>(views_.size()) &&
                         u.latent_channels == e.latent_channels && u.grid == e.grid() &&
                         u.text_dim == text_->dim(),
                     "the video model's views, latent channels, grid or text size do not fit "
                     "the encoders");
  TEVIR_THROW_UNLESS(static_cast<int>(text_classes_.size()) == text_->config().classes,
                     "one text class name per class is needed");
  if (!manifest_.contains("sampler"))
    manifest_["sampler"] = {{"ddim_steps", 20}, {"guidance", 1.0}};
}

std::string ModelBundle::id() const {
  const VqConfig& e = encoder_->config();
  return "tevir-" + std::to_string(e.grid()) + "x" + std::to_string(e.grid()) + "x" +
         std::to_string(e.latent_channels) + "-u" +
         std::to_string(video_->unet_config().base_channels) + "-h" + std::to_string(horizon()) +
         (manifest_.contains("name") ? "-" + manifest_["name"].get<std::string>() : "");
}

nlohmann::json ModelBundle::Save(const std::string& dir) const {
  std::error_code ec;
  fs::create_directories(dir, ec);
  TEVIR_THROW_UNLESS(!ec, "cannot create bundle folder '", dir, "': ", ec.message());
  nlohmann::json m = manifest_;
  const VqConfig& e = encoder_->config();
  const VideoUnetConfig& u = video_->unet_config();
  const DiffusionConfig& d = video_->diffusion_config();
  const TextEncoderConfig& t = text_->config();
  m["format"] = kFormat;
  m["version"] = kBundleVersion;
  m["image_size"] = e.image_size;
  m["views"] = views_;
  m["horizon"] = horizon();
  m["encoder"] = {{"file", "encoder.pt"},
                  {"type", "vq"},
                  {"image_size", e.image_size},
                  {"channels", e.channels},
                  {"latent_channels", e.latent_channels},
                  {"codebook_size", e.codebook_size},
                  {"downsamples", e.downsamples},
                  {"grid", e.grid()},
                  {"parameters", encoder_->parameter_count()}};
  m["latent"] = {{"grid", e.grid()},
                 {"channels", e.latent_channels},
                 {"mean", latent_mean_},
                 {"std", latent_std_},
                 {"layout", "per view: cell (y, x) then channel, standardised per channel"}};
  m["text"] = {{"file", "text.pt"},          {"type", "bow-mlp"},
               {"max_tokens", t.max_tokens}, {"word_dim", t.word_dim},
               {"hidden", t.hidden},         {"dim", t.dim},
               {"classes", text_classes_},   {"vocabulary", text_->tokenizer().ToJson()}};
  m["video"] = {
      {"file", "video.pt"},     {"views", u.views},     {"latent_channels", u.latent_channels},
      {"grid", u.grid},         {"frames", u.frames},   {"base_channels", u.base_channels},
      {"text_dim", u.text_dim}, {"heads", u.heads},     {"train_timesteps", d.train_timesteps},
      {"prediction", "v"},      {"schedule", "cosine"}, {"parameters", video_->parameter_count()}};
  std::vector<std::string> tasks;
  for (const auto& [task, frames] : mean_expert_) tasks.push_back(task);
  m["mean_expert"] = {{"file", "mean_expert.f32"}, {"tasks", tasks}, {"frames", horizon()}};

  encoder_->Save((fs::path(dir) / "encoder.pt").string());
  text_->Save((fs::path(dir) / "text.pt").string());
  video_->Save((fs::path(dir) / "video.pt").string(), /*training=*/false);
  {
    std::ofstream out(fs::path(dir) / "mean_expert.f32", std::ios::binary);
    for (const auto& [task, frames] : mean_expert_) {
      TEVIR_THROW_UNLESS(static_cast<int>(frames.size()) == horizon(), "mean expert of ", task,
                         " has ", frames.size(), " frames");
      for (const MultiViewLatent& frame : frames) {
        for (const Eigen::VectorXf& v : frame) {
          out.write(reinterpret_cast<const char*>(v.data()),
                    static_cast<std::streamsize>(sizeof(float) * v.size()));
        }
      }
    }
    TEVIR_THROW_UNLESS(out.good(), "cannot write ", dir, "/mean_expert.f32");
  }
  std::ofstream out(fs::path(dir) / "manifest.json");
  out << m.dump(1) << "\n";
  TEVIR_THROW_UNLESS(out.good(), "cannot write ", dir, "/manifest.json");
  return m;
}

std::shared_ptr<const ModelBundle> ModelBundle::Load(const std::string& dir) {
  TEVIR_THROW_UNLESS(fs::is_directory(dir), "bundle '", dir, "' is not a folder");
  const fs::path manifest_path = fs::path(dir) / "manifest.json";
  TEVIR_THROW_UNLESS(fs::exists(manifest_path), "bundle '", dir, "' has no manifest.json");
  nlohmann::json m;
  try {
    std::ifstream in(manifest_path);
    m = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    TEVIR_THROW_UNLESS(false, "bundle '", dir, "': manifest.json is not JSON: ", e.what());
  }
  TEVIR_THROW_UNLESS(m.is_object() && m.value("format", "") == kFormat, "bundle '", dir,
                     "': manifest.json is not a tevir bundle manifest (format != '", kFormat, "')");
  const int version = Get<int>(m, "manifest", "version");
  TEVIR_THROW_UNLESS(version == kBundleVersion, "bundle '", dir, "' has format version ", version,
                     "; this tevir reads version ", kBundleVersion);

  std::shared_ptr<ModelBundle> b(new ModelBundle());
  b->views_ = Get<std::vector<std::string>>(m, "manifest", "views");
  TEVIR_THROW_UNLESS(!b->views_.empty(), "manifest: 'views' is empty");

  // The image autoencoder.
  const nlohmann::json& enc = Section(m, "encoder");
  TEVIR_THROW_UNLESS(Get<std::string>(enc, "encoder", "type") == "vq",
                     "manifest: encoder.type must be 'vq'");
  auto vq = std::make_shared<VqAutoencoder>(VqAutoencoder::Load(FileOf(dir, enc, "encoder")));
  const VqConfig& e = vq->config();
  Agree(enc, "encoder", "image_size", e.image_size, "encoder.pt");
  Agree(enc, "encoder", "channels", e.channels, "encoder.pt");
  Agree(enc, "encoder", "latent_channels", e.latent_channels, "encoder.pt");
  Agree(enc, "encoder", "codebook_size", e.codebook_size, "encoder.pt");
  Agree(enc, "encoder", "downsamples", e.downsamples, "encoder.pt");
  Agree(m, "manifest", "image_size", e.image_size, "encoder.pt");
  b->encoder_ = vq;

  // The fast encoder distilled from it, where there is one (tevir-train distill).
  if (m.contains("fast_encoder")) {
    const nlohmann::json& fe = Section(m, "fast_encoder");
    auto fast = std::make_shared<FastEncoder>(FastEncoder::Load(FileOf(dir, fe, "fast_encoder")));
    const FastEncoderConfig& f = fast->config();
    Agree(fe, "fast_encoder", "channels", f.channels, fe.value("file", ""));
    Agree(fe, "fast_encoder", "downsamples", f.downsamples, fe.value("file", ""));
    TEVIR_THROW_UNLESS(f.image_size == e.image_size && f.latent_channels == e.latent_channels &&
                           f.downsamples == e.downsamples,
                       "bundle: the fast encoder's sizes (", f.image_size, " px, D ",
                       f.latent_channels, ", ", f.downsamples,
                       " downsamples) do not fit encoder.pt's (", e.image_size, " px, D ",
                       e.latent_channels, ", ", e.downsamples, ")");
    b->fast_encoder_ = fast;
  }

  // The latent statistics.
  const nlohmann::json& lat = Section(m, "latent");
  Agree(lat, "latent", "channels", e.latent_channels, "encoder.pt");
  Agree(lat, "latent", "grid", e.grid(), "encoder.pt");
  b->latent_mean_ = Get<std::vector<float>>(lat, "latent", "mean");
  b->latent_std_ = Get<std::vector<float>>(lat, "latent", "std");
  TEVIR_THROW_UNLESS(static_cast<int>(b->latent_mean_.size()) == e.latent_channels &&
                         static_cast<int>(b->latent_std_.size()) == e.latent_channels,
                     "manifest: latent.mean and latent.std need ", e.latent_channels,
                     " values each");
  for (float s : b->latent_std_) {
    TEVIR_THROW_UNLESS(std::isfinite(s) && s > 0, "manifest: latent.std must be positive");
  }

  // The text encoder.
  const nlohmann::json& txt = Section(m, "text");
  TEVIR_THROW_UNLESS(txt.contains("vocabulary"), "manifest: text has no 'vocabulary'");
  WordTokenizer tokenizer = WordTokenizer::FromJson(txt.at("vocabulary"));
  b->text_classes_ = Get<std::vector<std::string>>(txt, "text", "classes");
  TextEncoderConfig tc;
  tc.max_tokens = Get<int>(txt, "text", "max_tokens");
  tc.word_dim = Get<int>(txt, "text", "word_dim");
  tc.hidden = Get<int>(txt, "text", "hidden");
  tc.dim = Get<int>(txt, "text", "dim");
  tc.classes = static_cast<int>(b->text_classes_.size());
  b->text_ = std::make_shared<LearnedTextEncoder>(
      LearnedTextEncoder::Load(FileOf(dir, txt, "text"), std::move(tokenizer), tc));

  // The video model.
  const nlohmann::json& vid = Section(m, "video");
  TEVIR_THROW_UNLESS(Get<std::string>(vid, "video", "prediction") == "v",
                     "manifest: video.prediction must be 'v'");
  auto video = std::make_shared<VideoDiffusion>(VideoDiffusion::Load(FileOf(dir, vid, "video")));
  const VideoUnetConfig& u = video->unet_config();
  Agree(vid, "video", "views", u.views, "video.pt");
  Agree(vid, "video", "latent_channels", u.latent_channels, "video.pt");
  Agree(vid, "video", "grid", u.grid, "video.pt");
  Agree(vid, "video", "frames", u.frames, "video.pt");
  Agree(vid, "video", "base_channels", u.base_channels, "video.pt");
  Agree(vid, "video", "text_dim", u.text_dim, "video.pt");
  Agree(vid, "video", "heads", u.heads, "video.pt");
  Agree(vid, "video", "train_timesteps", video->diffusion_config().train_timesteps, "video.pt");
  Agree(m, "manifest", "horizon", u.frames + 1, "video.pt");
  TEVIR_THROW_UNLESS(u.views == static_cast<int>(b->views_.size()), "bundle: video.pt has ",
                     u.views, " views, the manifest lists ", b->views_.size());
  TEVIR_THROW_UNLESS(u.latent_channels == e.latent_channels && u.grid == e.grid(),
                     "bundle: video.pt's latent (", u.grid, "x", u.grid, "x", u.latent_channels,
                     ") does not fit encoder.pt's (", e.grid(), "x", e.grid(), "x",
                     e.latent_channels, ")");
  TEVIR_THROW_UNLESS(u.text_dim == b->text_->dim(), "bundle: video.pt takes text of ", u.text_dim,
                     " values, text.pt gives ", b->text_->dim());
  b->video_ = video;

  // The mean expert key frames.
  const nlohmann::json& me = Section(m, "mean_expert");
  const auto tasks = Get<std::vector<std::string>>(me, "mean_expert", "tasks");
  Agree(me, "mean_expert", "frames", u.frames + 1, "video.pt");
  const std::string me_path = FileOf(dir, me, "mean_expert");
  const size_t per_frame = b->views_.size() * static_cast<size_t>(e.latent_dim());
  const size_t expected = tasks.size() * static_cast<size_t>(u.frames + 1) * per_frame;
  TEVIR_THROW_UNLESS(fs::file_size(me_path) == expected * sizeof(float), "bundle: ", me_path,
                     " has ", fs::file_size(me_path), " bytes, expected ",
                     expected * sizeof(float));
  std::ifstream in(me_path, std::ios::binary);
  for (const std::string& task : tasks) {
    std::vector<MultiViewLatent>& frames = b->mean_expert_[task];
    for (int h = 0; h <= u.frames; ++h) {
      MultiViewLatent frame;
      for (size_t v = 0; v < b->views_.size(); ++v) {
        Eigen::VectorXf z(e.latent_dim());
        in.read(reinterpret_cast<char*>(z.data()),
                static_cast<std::streamsize>(sizeof(float) * z.size()));
        frame.push_back(std::move(z));
      }
      frames.push_back(std::move(frame));
    }
  }
  TEVIR_THROW_UNLESS(in.good(), "bundle: cannot read ", me_path);
  const nlohmann::json& s = Section(m, "sampler");
  const int steps = Get<int>(s, "sampler", "ddim_steps");
  const double guidance = Get<double>(s, "sampler", "guidance");
  TEVIR_THROW_UNLESS(steps >= 1 && steps <= video->diffusion_config().train_timesteps,
                     "manifest: sampler.ddim_steps must be in [1, ",
                     video->diffusion_config().train_timesteps, "], got ", steps);
  TEVIR_THROW_UNLESS(std::isfinite(guidance) && guidance >= 0,
                     "manifest: sampler.guidance must be finite and >= 0");
  b->manifest_ = std::move(m);
  return b;
}

void ModelBundle::Standardise(Eigen::VectorXf& v) const {
  const int d = encoder_->config().latent_channels;
  for (int i = 0; i < v.size(); ++i) v[i] = (v[i] - latent_mean_[i % d]) / latent_std_[i % d];
}

void ModelBundle::Destandardise(Eigen::VectorXf& v) const {
  const int d = encoder_->config().latent_channels;
  for (int i = 0; i < v.size(); ++i) v[i] = v[i] * latent_std_[i % d] + latent_mean_[i % d];
}

MultiViewLatent ModelBundle::SnapViews(const MultiViewLatent& latent) const {
  MultiViewLatent raw = latent;
  for (Eigen::VectorXf& v : raw) {
    TEVIR_THROW_UNLESS(v.size() == latent_dim(), "a latent to snap has ", v.size(),
                       " values, expected ", latent_dim());
    Destandardise(v);
  }
  MultiViewLatent snapped = encoder_->Snap(raw);
  for (Eigen::VectorXf& v : snapped) Standardise(v);
  return snapped;
}

ModelBundle::Encoder ModelBundle::Checked(Encoder which) const {
  TEVIR_THROW_UNLESS(which != Encoder::kFast || fast_encoder_ != nullptr, "bundle ", id(),
                     " has no fast encoder (manifest 'fast_encoder'; make one with tevir-train "
                     "distill)");
  return which;
}

MultiViewLatent ModelBundle::EncodeViews(const std::vector<const RgbImage*>& views,
                                         Encoder which) const {
  Checked(which);
  MultiViewLatent z = which == Encoder::kFast         ? fast_encoder_->Encode(views, *encoder_)
                      : which == Encoder::kContinuous ? encoder_->EncodeContinuous(views)
                                                      : encoder_->Encode(views);
  for (Eigen::VectorXf& v : z) Standardise(v);
  return z;
}

std::vector<RgbImage> ModelBundle::DecodeViews(const MultiViewLatent& latent) const {
  return std::move(DecodeFrames({latent}).front());
}

std::vector<std::vector<RgbImage>> ModelBundle::DecodeFrames(
    const std::vector<MultiViewLatent>& frames) const {
  MultiViewLatent raw;
  for (const MultiViewLatent& frame : frames) {
    for (const Eigen::VectorXf& v : frame) {
      TEVIR_THROW_UNLESS(v.size() == latent_dim(), "a latent has ", v.size(), " values, expected ",
                         latent_dim());
      raw.push_back(v);
      Destandardise(raw.back());
    }
  }
  if (raw.empty()) return std::vector<std::vector<RgbImage>>(frames.size());
  std::vector<RgbImage> images = encoder_->Decode(encoder_->Snap(raw));
  std::vector<std::vector<RgbImage>> out;
  size_t next = 0;
  for (const MultiViewLatent& frame : frames) {
    std::vector<RgbImage> views;
    for (size_t v = 0; v < frame.size(); ++v) views.push_back(std::move(images[next++]));
    out.push_back(std::move(views));
  }
  return out;
}

std::vector<float> ModelBundle::EmbedText(const std::string& text) const {
  {
    std::lock_guard<std::mutex> lock(text_cache_->mutex);
    auto it = text_cache_->embeddings.find(text);
    if (it != text_cache_->embeddings.end()) return it->second;
  }
  std::vector<float> embedding = text_->Embed(text);
  std::lock_guard<std::mutex> lock(text_cache_->mutex);
  // Bounded: a client that sends a new instruction per episode empties it now and then.
  if (text_cache_->embeddings.size() >= kTextCacheSize) text_cache_->embeddings.clear();
  text_cache_->embeddings.emplace(text, embedding);
  return embedding;
}

SampleOptions ModelBundle::default_sampling() const {
  SampleOptions o;
  o.ddim_steps = manifest_["sampler"]["ddim_steps"].get<int>();
  o.guidance = manifest_["sampler"]["guidance"].get<double>();
  return o;
}

std::vector<MultiViewLatent> ModelBundle::GeneratePlan(const MultiViewLatent& first,
                                                       const std::string& text,
                                                       const SampleOptions& options) const {
  return std::move(GeneratePlans({&first}, {text}, {options.seed}, options).front());
}

std::vector<std::vector<MultiViewLatent>> ModelBundle::GeneratePlans(
    const std::vector<const MultiViewLatent*>& firsts, const std::vector<std::string>& texts,
    const std::vector<uint64_t>& seeds, const SampleOptions& options) const {
  TEVIR_THROW_UNLESS(texts.size() == firsts.size(), "plans for ", firsts.size(),
                     " first frames with ", texts.size(), " instructions");
  std::vector<std::vector<float>> flats, embeddings;
  for (const MultiViewLatent* first : firsts) {
    TEVIR_THROW_UNLESS(first != nullptr, "a plan needs its first latent");
    TEVIR_THROW_UNLESS(first->size() == views_.size(), "the first frame has ", first->size(),
                       " views, the bundle takes ", views_.size());
    std::vector<float> flat;
    flat.reserve(views_.size() * static_cast<size_t>(latent_dim()));
    for (const Eigen::VectorXf& v : *first) {
      TEVIR_THROW_UNLESS(v.size() == latent_dim(), "a first-frame latent has ", v.size(),
                         " values, expected ", latent_dim());
      flat.insert(flat.end(), v.data(), v.data() + v.size());
    }
    flats.push_back(std::move(flat));
  }
  for (const std::string& text : texts) embeddings.push_back(EmbedText(text));
  std::vector<const std::vector<float>*> first_ptrs, text_ptrs;
  for (size_t i = 0; i < flats.size(); ++i) {
    first_ptrs.push_back(&flats[i]);
    text_ptrs.push_back(&embeddings[i]);
  }
  const std::vector<std::vector<float>> videos =
      video_->SampleBatch(first_ptrs, text_ptrs, seeds, options);
  // Every generated cell is snapped to its nearest codebook vector: plan frames then live in
  // the same discrete set as encoded observations, and small sampling noise disappears.
  MultiViewLatent generated;
  const size_t frame = views_.size() * static_cast<size_t>(latent_dim());
  for (const std::vector<float>& video : videos) {
    for (int h = 1; h < horizon(); ++h) {
      for (size_t v = 0; v < views_.size(); ++v) {
        const float* p = video.data() + (h - 1) * frame + v * static_cast<size_t>(latent_dim());
        generated.push_back(Eigen::Map<const Eigen::VectorXf>(p, latent_dim()));
      }
    }
  }
  MultiViewLatent snapped = SnapViews(generated);
  std::vector<std::vector<MultiViewLatent>> plans;
  size_t next = 0;
  for (const MultiViewLatent* first : firsts) {
    std::vector<MultiViewLatent> plan{*first};
    for (int h = 1; h < horizon(); ++h) {
      MultiViewLatent z;
      for (size_t v = 0; v < views_.size(); ++v) z.push_back(std::move(snapped[next++]));
      plan.push_back(std::move(z));
    }
    plans.push_back(std::move(plan));
  }
  return plans;
}

std::vector<std::string> ModelBundle::task_names() const {
  return manifest_.at("mean_expert").at("tasks").get<std::vector<std::string>>();
}

const std::vector<MultiViewLatent>* ModelBundle::mean_expert(const std::string& task) const {
  auto it = mean_expert_.find(task);
  return it == mean_expert_.end() ? nullptr : &it->second;
}

BundleImageEncoder::BundleImageEncoder(std::shared_ptr<const ModelBundle> bundle,
                                       ModelBundle::Encoder which)
    : bundle_(std::move(bundle)), which_(which) {
  TEVIR_THROW_UNLESS(bundle_ != nullptr, "BundleImageEncoder needs a bundle");
  bundle_->Checked(which_);
}

Eigen::VectorXf BundleImageEncoder::Encode(const RgbImage& image) const {
  return bundle_->EncodeViews({&image}, which_)[0];
}

MultiViewLatent BundleImageEncoder::EncodeViews(const std::vector<const RgbImage*>& views) const {
  return bundle_->EncodeViews(views, which_);
}

std::vector<MultiViewLatent> BundleImageEncoder::EncodeBatch(
    const std::vector<std::vector<const RgbImage*>>& observations) const {
  // The encoder treats each image alone, so one pass over all views gives each observation's
  // latents as EncodeViews would.
  std::vector<const RgbImage*> all;
  for (const auto& views : observations) all.insert(all.end(), views.begin(), views.end());
  std::vector<MultiViewLatent> out;
  if (all.empty()) return std::vector<MultiViewLatent>(observations.size());
  // At most kMaxImagesPerPass per pass: past about 16 images libtorch's CPU convolution
  // takes another path that costs 3 to 8 times more per image (tevir-server bench-step).
  MultiViewLatent z;
  for (size_t i = 0; i < all.size(); i += kMaxImagesPerPass) {
    const std::vector<const RgbImage*> part(
        all.begin() + static_cast<std::ptrdiff_t>(i),
        all.begin() + static_cast<std::ptrdiff_t>(std::min(all.size(), i + kMaxImagesPerPass)));
    for (Eigen::VectorXf& v : bundle_->EncodeViews(part, which_)) z.push_back(std::move(v));
  }
  size_t next = 0;
  for (const auto& views : observations) {
    MultiViewLatent one;
    for (size_t v = 0; v < views.size(); ++v) one.push_back(std::move(z[next++]));
    out.push_back(std::move(one));
  }
  return out;
}

DiffusionPlanSource::DiffusionPlanSource(std::shared_ptr<const ModelBundle> bundle,
                                         SampleOptions options, bool snap_first)
    : bundle_(std::move(bundle)), options_(options), snap_first_(snap_first) {
  TEVIR_THROW_UNLESS(bundle_ != nullptr, "DiffusionPlanSource needs a bundle");
}

PlanFrames DiffusionPlanSource::MakePlan(const PlanRequest& request) const {
  return std::move(MakePlans({request}).front());
}

std::vector<PlanFrames> DiffusionPlanSource::MakePlans(
    const std::vector<PlanRequest>& requests) const {
  std::vector<const MultiViewLatent*> firsts;
  std::vector<std::string> texts;
  std::vector<uint64_t> seeds;
  std::vector<MultiViewLatent> snapped;
  snapped.reserve(requests.size());  // firsts point into it
  for (const PlanRequest& r : requests) {
    TEVIR_THROW_UNLESS(r.first_latent != nullptr, "a diffusion plan needs the first latent");
    if (snap_first_) {
      snapped.push_back(bundle_->SnapViews(*r.first_latent));
      firsts.push_back(&snapped.back());
    } else {
      firsts.push_back(r.first_latent);
    }
    texts.push_back(r.text);
    seeds.push_back(r.seed);
  }
  const std::vector<std::vector<MultiViewLatent>> latents =
      bundle_->GeneratePlans(firsts, texts, seeds, options_);
  std::vector<PlanFrames> plans;
  for (size_t i = 0; i < requests.size(); ++i) {
    PlanFrames plan;
    plan.latents = latents[i];
    plan.model_id = bundle_->id();
    if (requests[i].with_images) AddImages(requests[i], &plan);
    plans.push_back(std::move(plan));
  }
  return plans;
}

void DiffusionPlanSource::AddImages(const PlanRequest& request, PlanFrames* plan) const {
  TEVIR_THROW_UNLESS(plan != nullptr, "AddImages needs a plan");
  if (!plan->images.empty()) return;
  // Frame 0 is the observation itself when its images came with the request.
  const bool first_given = request.first_images != nullptr;
  const std::vector<MultiViewLatent> to_decode(plan->latents.begin() + (first_given ? 1 : 0),
                                               plan->latents.end());
  if (first_given) plan->images.push_back(*request.first_images);
  for (auto& frame : bundle_->DecodeFrames(to_decode)) plan->images.push_back(std::move(frame));
}

}  // namespace tevir
