// The extension `_tevir` of the Python package `tevir` (docs/python.md): the reward service's
// client for Python RL code. Views come as numpy H×W×3 uint8 arrays (or encoded PNG/JPEG bytes);
// every wait on DDS releases the GIL.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cstring>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "base/check.h"
#include "clients/client_errors.h"
#include "clients/python/binding.h"
#include "clients/reward_client.h"
#include "idl/dds.h"
#include "idl/messages.h"

namespace py = pybind11;

namespace tevir::python {

std::chrono::milliseconds Ms(double seconds) {
  TEVIR_THROW_UNLESS(seconds >= 0 && seconds < 1e7, "timeout must be in [0, 1e7) s, got ", seconds);
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1e3));
}

dds::DdsConfig ConfigOf(uint32_t domain, const std::string& tag, const std::string& interface,
                        const std::string& keystore, const std::string& enclave,
                        const std::string& topic_prefix) {
  dds::DdsConfig c;
  c.domain_id = domain;
  c.tag = tag;
  c.interface = interface;
  c.keystore = keystore;
  c.enclave = enclave;
  c.topic_prefix = topic_prefix;
  return c;
}

py::dict WaitForServer(clients::RewardClient& client, double timeout_s) {
  msg::ServerStatus s;
  {
    py::gil_scoped_release release;
    s = client.WaitForServer(Ms(timeout_s));
  }
  py::dict d;
  d["server_id"] = s.server_id;
  d["model_id"] = s.model_id;
  d["episodes_active"] = s.episodes_active;
  d["queue_depth"] = s.queue_depth;
  d["load"] = s.load;
  return d;
}

Reward FromMsg(const msg::Reward& r) {
  return Reward{r.episode, r.step, r.total,  r.dist,        r.prog,
                r.expl,    r.m,    r.h_star, r.used_sparse, msg::StatusName(r.status)};
}

namespace {

// One view from a numpy H×W×3 uint8 array, or from PNG/JPEG bytes (the server decodes them).
msg::Image ViewOf(const std::string& name, const py::handle& value) {
  msg::Image image;
  image.name = name;
  if (py::isinstance<py::bytes>(value)) {
    const std::string bytes = value.cast<std::string>();
    image.data.assign(bytes.begin(), bytes.end());
    const bool png = bytes.size() >= 4 && std::memcmp(bytes.data(), "\x89PNG", 4) == 0;
    const bool jpeg = bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0xFF &&
                      static_cast<unsigned char>(bytes[1]) == 0xD8;
    TEVIR_THROW_UNLESS(png || jpeg, "view '", name, "': bytes that are neither PNG nor JPEG");
    image.encoding = png ? msg::Encoding::kPng : msg::Encoding::kJpeg;
    return image;  // width and height come from the encoded header (server side)
  }
  const auto array = py::array::ensure(value);
  TEVIR_THROW_UNLESS(array, "view '", name, "': not an array or bytes");
  TEVIR_THROW_UNLESS(array.dtype().is(py::dtype::of<uint8_t>()), "view '", name,
                     "': dtype must be uint8, got ", std::string(py::str(array.dtype())));
  TEVIR_THROW_UNLESS(array.ndim() == 3 && array.shape(2) == 3, "view '", name,
                     "': shape must be (H, W, 3)");
  const auto c = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>::ensure(array);
  image.width = static_cast<uint32_t>(c.shape(1));
  image.height = static_cast<uint32_t>(c.shape(0));
  image.encoding = msg::Encoding::kRgb8;
  image.data.assign(c.data(), c.data() + c.size());
  return image;
}

// The views of an observation from a dict name → view (in the dict's order) or a list of
// (name, view) pairs.
std::vector<msg::Image> ViewsOf(const py::object& views) {
  std::vector<msg::Image> out;
  if (py::isinstance<py::dict>(views)) {
    for (const auto& [k, v] : views.cast<py::dict>())
      out.push_back(ViewOf(k.cast<std::string>(), v));
  } else {
    for (const auto& item : views) {
      const auto pair = item.cast<py::tuple>();
      TEVIR_THROW_UNLESS(pair.size() == 2, "views: a list of (name, image) pairs");
      out.push_back(ViewOf(pair[0].cast<std::string>(), pair[1]));
    }
  }
  TEVIR_THROW_UNLESS(!out.empty(), "an observation needs at least one view");
  return out;
}

// A Reward still to come (RewardClient.send).
class PendingReward {
 public:
  explicit PendingReward(std::future<msg::Reward> f) : future_(std::move(f)) {}
  bool done() const {
    // A result already taken is done too.
    return !future_.valid() ||
           future_.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
  }
  Reward result() {
    TEVIR_THROW_UNLESS(future_.valid(), "result() was already taken");
    msg::Reward r;
    {
      py::gil_scoped_release release;
      r = future_.get();
    }
    return FromMsg(r);
  }

 private:
  std::future<msg::Reward> future_;
};

// A DDS participant and a RewardClient for one source.
class Client {
 public:
  Client(const std::string& source, uint32_t domain, const std::string& tag,
         const std::string& interface, const std::string& keystore, const std::string& enclave,
         const std::string& topic_prefix)
      : participant_(ConfigOf(domain, tag, interface, keystore, enclave, topic_prefix)),
        client_(std::make_unique<clients::RewardClient>(participant_, source)) {}

  py::dict WaitForServer(double timeout_s) { return python::WaitForServer(client(), timeout_s); }
  uint64_t StartEpisode(const std::string& task, const std::string& text, uint64_t seed) {
    clients::EpisodeSpec spec{task, text, {}};
    spec.overrides.seed = seed;
    py::gil_scoped_release release;
    return client().StartEpisode(spec);
  }
  void EndEpisode(uint64_t episode) {
    py::gil_scoped_release release;
    client().EndEpisode(episode);
  }
  msg::Observation Observation(uint64_t episode, uint32_t step, const py::object& views, bool last,
                               py::object sparse) {
    msg::Observation o;
    o.source = client().source();
    o.episode = episode;
    o.step = step;
    o.views = ViewsOf(views);
    o.last = last;
    if (!sparse.is_none()) {
      o.has_sparse = true;
      o.sparse_reward = sparse.cast<double>();
    }
    o.stamp_ns = msg::NowNs();
    return o;
  }
  Reward Score(uint64_t episode, uint32_t step, const py::object& views, bool last,
               py::object sparse, double timeout_s) {
    const msg::Observation o = Observation(episode, step, views, last, std::move(sparse));
    msg::Reward r;
    {
      py::gil_scoped_release release;
      r = client().Score(o, Ms(timeout_s));
    }
    return FromMsg(r);
  }
  std::unique_ptr<PendingReward> Send(uint64_t episode, uint32_t step, const py::object& views,
                                      bool last, py::object sparse, double timeout_s) {
    const msg::Observation o = Observation(episode, step, views, last, std::move(sparse));
    std::future<msg::Reward> f;
    {
      py::gil_scoped_release release;
      f = client().Send(o, Ms(timeout_s));
    }
    return std::make_unique<PendingReward>(std::move(f));
  }
  const std::string& source() { return client().source(); }
  void Close() {
    py::gil_scoped_release release;
    client_.reset();
  }

 private:
  clients::RewardClient& client() {
    TEVIR_THROW_UNLESS(client_ != nullptr, "the client is closed");
    return *client_;
  }
  dds::Participant participant_;
  std::unique_ptr<clients::RewardClient> client_;
};

}  // namespace
}  // namespace tevir::python

PYBIND11_MODULE(_tevir, m) {
  namespace tp = tevir::python;
  m.doc() = "TeViR rewards from a running tevir-server over DDS (docs/python.md)";

  // Errors mirror the C++ ones: StatusError carries the server's status, TimeoutError is also
  // Python's TimeoutError, InvalidArgument is also ValueError.
  static py::exception<tevir::clients::StatusError> status_error(m, "StatusError");
  static py::object timeout_error =
      py::reinterpret_borrow<py::object>(py::module_::import("builtins").attr("TimeoutError"));
  static py::exception<tevir::InvalidArgument> invalid(m, "InvalidArgument", PyExc_ValueError);
  m.attr("TimeoutError") = timeout_error;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const tevir::clients::StatusError& e) {
      const py::object cls = status_error;
      py::object err = cls(e.what());
      err.attr("status") = tevir::msg::StatusName(e.status());
      err.attr("server_message") = e.peer_message();
      PyErr_SetObject(cls.ptr(), err.ptr());
    } catch (const tevir::clients::TimeoutError& e) {
      PyErr_SetString(timeout_error.ptr(), e.what());
    } catch (const tevir::InvalidArgument& e) {
      invalid(e.what());
    }
  });

  py::class_<tp::Reward>(m, "Reward", "one step's reward and its components (docs/reward.md)")
      .def_readonly("episode", &tp::Reward::episode)
      .def_readonly("step", &tp::Reward::step)
      .def_readonly("total", &tp::Reward::total)
      .def_readonly("dist", &tp::Reward::dist)
      .def_readonly("prog", &tp::Reward::prog)
      .def_readonly("expl", &tp::Reward::expl)
      .def_readonly("m", &tp::Reward::m, "the progress pointer M_t")
      .def_readonly("h_star", &tp::Reward::h_star)
      .def_readonly("used_sparse", &tp::Reward::used_sparse)
      .def_readonly("status", &tp::Reward::status)
      .def("__repr__", [](const tp::Reward& r) {
        return "tevir.Reward(step=" + std::to_string(r.step) +
               ", total=" + std::to_string(r.total) + ", m=" + std::to_string(r.m) + ")";
      });

  py::class_<tp::PendingReward>(m, "PendingReward", "a Reward still to come (RewardClient.send)")
      .def("done", &tp::PendingReward::done, "whether the answer has arrived")
      .def("result", &tp::PendingReward::result,
           "waits (without the GIL) and returns the Reward; raises StatusError or TimeoutError");

  py::class_<tp::Client>(m, "RewardClient",
                         "a client of tevir-server for one source (an environment instance)")
      .def(py::init<const std::string&, uint32_t, const std::string&, const std::string&,
                    const std::string&, const std::string&, const std::string&>(),
           py::arg("source"), py::arg("domain") = 0, py::arg("tag") = "",
           py::arg("interface") = "lo", py::arg("keystore") = "", py::arg("enclave") = "",
           py::arg("topic_prefix") = "tevir/")
      .def_property_readonly("source", &tp::Client::source)
      .def("wait_for_server", &tp::Client::WaitForServer, py::arg("timeout") = 10.0,
           "waits for a server's heartbeat; returns it as a dict; raises TimeoutError")
      .def("start_episode", &tp::Client::StartEpisode, py::arg("task"), py::arg("text"),
           py::arg("seed") = 0, "publishes the Task of a new episode and returns its number")
      .def("end_episode", &tp::Client::EndEpisode, py::arg("episode"))
      .def("reward", &tp::Client::Score, py::arg("episode"), py::arg("step"), py::arg("views"),
           py::arg("last") = false, py::arg("sparse") = py::none(), py::arg("timeout") = 10.0,
           "sends one observation and waits for its Reward. views: {name: H×W×3 uint8 array or "
           "PNG/JPEG bytes}. Raises StatusError (the server's status) or TimeoutError")
      .def("send", &tp::Client::Send, py::arg("episode"), py::arg("step"), py::arg("views"),
           py::arg("last") = false, py::arg("sparse") = py::none(), py::arg("timeout") = 10.0,
           "sends one observation and returns a PendingReward at once")
      .def("close", &tp::Client::Close, "stops the client (also when it is garbage-collected)");

  tp::BindSim(m);
}
