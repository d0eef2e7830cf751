#include "clients/observation.h"

#include "base/check.h"

namespace tevir {

msg::Observation MakeObservation(const std::string& source, uint64_t episode, uint32_t step,
                                 const std::vector<std::string>& names,
                                 const std::vector<RgbImage>& images) {
  TEVIR_THROW_UNLESS(names.size() == images.size(), names.size(), " view names for ", images.size(),
                     " images");
  msg::Observation o;
  o.source = source;
  o.episode = episode;
  o.step = step;
  for (size_t v = 0; v < images.size(); ++v) {
    o.views.push_back(msg::Image{names[v], static_cast<uint32_t>(images[v].width),
                                 static_cast<uint32_t>(images[v].height), msg::Encoding::kRgb8,
                                 images[v].pixels});
  }
  o.stamp_ns = msg::NowNs();
  return o;
}

}  // namespace tevir
