#include "sim_bridge/renderer.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cstring>

#include "base/check.h"
#include "sim_bridge/mujoco_error.h"

namespace tevir::sim {

struct Renderer::Impl {
  mjvScene scene;
  mjvOption option;
  mjvPerturb perturb;
  mjrContext context;
  std::vector<mjvCamera> cams;
  std::vector<unsigned char> buffer;  // all cameras side by side, bottom row first

  Impl() {
    mjv_defaultScene(&scene);
    mjv_defaultOption(&option);
    mjv_defaultPerturb(&perturb);
    mjr_defaultContext(&context);
  }
  ~Impl() {
    mjr_freeContext(&context);
    mjv_freeScene(&scene);
  }
};

Renderer::Renderer(const mjModel* model, int width, int height, std::vector<std::string> cameras)
    : width_(width), height_(height), cameras_(std::move(cameras)) {
  InstallMujocoHooks();
  TEVIR_THROW_UNLESS(width > 0 && height > 0 && width <= 4096 && height <= 4096,
                     "render size must be in [1, 4096], got ", width, "x", height);
  TEVIR_THROW_UNLESS(!cameras_.empty(), "the renderer needs at least one camera");
  egl_ = std::make_unique<EglContext>();
  impl_ = std::make_unique<Impl>();
  for (const std::string& name : cameras_) {
    const int id = mj_name2id(model, mjOBJ_CAMERA, name.c_str());
    TEVIR_THROW_UNLESS(id >= 0, "the model has no camera '", name, "'");
    mjvCamera cam;
    mjv_defaultCamera(&cam);
    cam.type = mjCAMERA_FIXED;
    cam.fixedcamid = id;
    impl_->cams.push_back(cam);
  }
  // The offscreen buffer must hold every camera side by side: make the context from a copy of
  // the model with a big enough buffer (the context reads only the model's visual settings and
  // assets at creation; rendering uses the caller's model).
  std::unique_ptr<mjModel, void (*)(mjModel*)> copy(mj_copyModel(nullptr, model), mj_deleteModel);
  TEVIR_THROW_UNLESS(copy != nullptr, "cannot copy the MuJoCo model for rendering");
  const int total_width = width * static_cast<int>(cameras_.size());
  copy->vis.global.offwidth = std::max(copy->vis.global.offwidth, total_width);
  copy->vis.global.offheight = std::max(copy->vis.global.offheight, height);
  // Settings for small images on a software rasteriser (measured in docs/sim.md, Rendering):
  // shadow maps (4096² in the scenes), reflections and 4× multisampling dominate llvmpipe's
  // time and add little at 64×64, and 12-slice curved geoms look the same at that size.
  copy->vis.quality.shadowsize = 0;
  copy->vis.quality.offsamples = 0;
  copy->vis.quality.numslices = 12;
  copy->vis.quality.numstacks = 6;
  copy->vis.quality.numquads = 1;
  mjv_makeScene(model, &impl_->scene, 2000);
  impl_->scene.flags[mjRND_SHADOW] = 0;
  impl_->scene.flags[mjRND_REFLECTION] = 0;
  mjr_makeContext(copy.get(), &impl_->context, mjFONTSCALE_50);
  mjr_setBuffer(mjFB_OFFSCREEN, &impl_->context);
  TEVIR_THROW_UNLESS(impl_->context.currentBuffer == mjFB_OFFSCREEN,
                     "MuJoCo could not select its offscreen buffer");
  impl_->buffer.resize(static_cast<size_t>(total_width) * height * 3);
}

Renderer::~Renderer() {
  // MuJoCo's GL objects belong to this renderer's context: make it current before freeing
  // them (another renderer's context may be current on this thread). If the context is still
  // current on another thread (a misuse: destroy a renderer on the thread that renders), the
  // GL objects are left to the context's destruction rather than freed in a wrong context.
  bool current = false;
  try {
    if (egl_) {
      egl_->MakeCurrent();
      current = true;
    }
  } catch (const EglError&) {
  }
  if (current) {
    impl_.reset();
  } else if (impl_) {
    mjv_freeScene(&impl_->scene);
    impl_.release();  // its GL names die with the context
  }
  egl_.reset();
}

std::vector<RgbImage> Renderer::Render(const mjModel* model, const mjData* data) {
  egl_->MakeCurrent();
  mjData* d = const_cast<mjData*>(data);  // mjv_updateScene only reads the data
  const int n = static_cast<int>(cameras_.size());
  // Geometry once, then only the camera per view.
  mjv_updateScene(model, d, &impl_->option, &impl_->perturb, &impl_->cams[0], mjCAT_ALL,
                  &impl_->scene);
  for (int i = 0; i < n; ++i) {
    if (i > 0) mjv_updateCamera(model, d, &impl_->cams[i], &impl_->scene);
    const mjrRect viewport = {i * width_, 0, width_, height_};
    mjr_render(viewport, &impl_->scene, &impl_->context);
  }
  const mjrRect all = {0, 0, width_ * n, height_};
  mjr_readPixels(impl_->buffer.data(), nullptr, all, &impl_->context);

  // Split the strip per camera and flip rows (OpenGL's first row is the bottom one).
  std::vector<RgbImage> out;
  const size_t stride = static_cast<size_t>(width_) * n * 3;
  for (int i = 0; i < n; ++i) {
    RgbImage image(width_, height_);
    for (int r = 0; r < height_; ++r) {
      const unsigned char* src = impl_->buffer.data() +
                                 static_cast<size_t>(height_ - 1 - r) * stride +
                                 static_cast<size_t>(i) * width_ * 3;
      std::memcpy(image.pixels.data() + static_cast<size_t>(r) * width_ * 3, src,
                  static_cast<size_t>(width_) * 3);
    }
    out.push_back(std::move(image));
  }
  return out;
}

}  // namespace tevir::sim
