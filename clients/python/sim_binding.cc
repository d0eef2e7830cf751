// `_tevir.SimClient`: one environment of a tevir-sim bridge, driven from Python, with the
// Reward the server gives each of its steps (docs/python.md). `tevir.Env` is built on it.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "base/check.h"
#include "clients/client_errors.h"
#include "clients/python/binding.h"
#include "clients/reward_client.h"
#include "clients/sim_client.h"
#include "idl/dds.h"
#include "idl/messages.h"
#include "idl/qos.h"

namespace py = pybind11;

namespace tevir::python {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

py::array_t<double> ArrayOf(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

// An Observation as a dict; views as H×W×3 uint8 arrays (the bridge sends raw RGB8), any other
// encoding as its bytes.
py::dict DictOf(const msg::Observation& o) {
  py::dict d;
  d["source"] = o.source;
  d["episode"] = o.episode;
  d["step"] = o.step;
  d["last"] = o.last;
  d["state"] = ArrayOf(o.state);
  py::dict views;
  for (const msg::Image& image : o.views) {
    if (image.encoding == msg::Encoding::kRgb8 &&
        image.data.size() == static_cast<size_t>(image.width) * image.height * 3) {
      py::array_t<uint8_t> a({static_cast<py::ssize_t>(image.height),
                              static_cast<py::ssize_t>(image.width), py::ssize_t{3}});
      std::copy(image.data.begin(), image.data.end(), a.mutable_data());
      views[py::str(image.name)] = a;
    } else {
      views[py::str(image.name)] =
          py::bytes(reinterpret_cast<const char*>(image.data.data()), image.data.size());
    }
  }
  d["views"] = views;
  d["success"] = o.has_sparse && o.sparse_reward > 0.5;
  d["sparse"] = o.has_sparse ? py::object(py::float_(o.sparse_reward)) : py::none();
  d["shaped"] = o.has_shaped ? py::object(py::float_(o.shaped_reward)) : py::none();
  d["expert_action"] =
      o.expert_action.empty() ? py::object(py::none()) : py::object(ArrayOf(o.expert_action));
  return d;
}

// Waits for `future` without the GIL, in slices, so that Ctrl-C still reaches Python.
template <typename T>
T WaitInterruptibly(std::future<T>& future) {
  for (;;) {
    bool ready;
    {
      py::gil_scoped_release release;
      ready = future.wait_for(milliseconds(100)) == std::future_status::ready;
    }
    if (ready) return future.get();
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  }
}

class Sim {
 public:
  Sim(const std::string& source, uint32_t domain, const std::string& tag,
      const std::string& interface, const std::string& keystore, const std::string& enclave,
      const std::string& topic_prefix, bool rewards)
      : participant_(ConfigOf(domain, tag, interface, keystore, enclave, topic_prefix)),
        sim_(std::make_unique<clients::SimClient>(participant_, source)) {
    if (!rewards) return;
    // The bridge publishes this source's Task and Observations; this client only watches their
    // Rewards, under a source name of its own.
    rewards_ = std::make_unique<clients::RewardClient>(participant_, "py-" + source, 0,
                                                       std::vector<std::string>{source});
    resend_ = std::make_unique<dds::Writer<msg::Observation>>(
        participant_, dds::kObservationTopic, dds::QosProfile::kObservation,
        participant_.source_partitions() ? participant_.PartitionsOf(source)
                                         : std::vector<std::string>{});
  }

  const std::string& source() { return sim().source(); }

  void WaitForBridge(double timeout_s) {
    py::gil_scoped_release release;
    sim().WaitForBridge(Ms(timeout_s));
  }

  py::dict WaitForServer(double timeout_s) { return python::WaitForServer(rewards(), timeout_s); }

  py::dict Reset(const std::string& task, uint64_t seed, uint32_t max_steps,
                 const std::string& text, double timeout_s) {
    clients::SimResetSpec spec;
    spec.task_name = task;
    spec.seed = seed;
    spec.max_steps = max_steps;
    spec.text = text;
    const milliseconds timeout = Ms(timeout_s);
    {
      py::gil_scoped_release release;
      latest_ = sim().Reset(spec, timeout);
    }
    return DictOf(*latest_);
  }

  py::dict Step(const py::array_t<double, py::array::c_style | py::array::forcecast>& action,
                double timeout_s) {
    TEVIR_THROW_UNLESS(latest_.has_value(), "step() before reset()");
    TEVIR_THROW_UNLESS(action.ndim() == 1, "the action must be a flat array");
    const std::vector<double> a(action.data(), action.data() + action.size());
    const milliseconds timeout = Ms(timeout_s);
    {
      py::gil_scoped_release release;
      latest_ = sim().Step(a, timeout);
    }
    return DictOf(*latest_);
  }

  // The Reward of the latest Observation. A BUSY answer means the server took nothing of it:
  // it is sent again, up to `busy_retries` times, with a backoff from 5 ms to 0.5 s.
  Reward RewardOfLatest(double timeout_s, int busy_retries) {
    TEVIR_THROW_UNLESS(latest_.has_value(), "reward() before reset()");
    const msg::Observation obs = *latest_;
    const milliseconds timeout = Ms(timeout_s);
    milliseconds backoff(5);
    for (int retry = 0;; ++retry) {
      auto promise = std::make_shared<std::promise<msg::Reward>>();
      std::future<msg::Reward> future = promise->get_future();
      {
        py::gil_scoped_release release;
        rewards().Expect(obs, timeout, [promise](const clients::RewardResult& r) {
          if (r.reward) {
            promise->set_value(*r.reward);
          } else {
            promise->set_exception(r.error);
          }
        });
        if (retry > 0) resend_->Write(obs);
      }
      try {
        return FromMsg(WaitInterruptibly(future));
      } catch (const clients::StatusError& e) {
        if (e.status() != msg::Status::kBusy || retry >= busy_retries) throw;
      }
      py::gil_scoped_release release;
      std::this_thread::sleep_for(backoff);
      backoff = std::min(backoff * 2, milliseconds(500));
    }
  }

  uint64_t episode() { return sim().episode(); }
  uint32_t step() { return sim().step(); }

  void Close() {
    py::gil_scoped_release release;
    resend_.reset();
    rewards_.reset();
    sim_.reset();
  }

 private:
  clients::SimClient& sim() {
    TEVIR_THROW_UNLESS(sim_ != nullptr, "the client is closed");
    return *sim_;
  }
  clients::RewardClient& rewards() {
    TEVIR_THROW_UNLESS(sim_ != nullptr, "the client is closed");
    TEVIR_THROW_UNLESS(rewards_ != nullptr, "this SimClient was made with rewards=False");
    return *rewards_;
  }

  dds::Participant participant_;
  std::unique_ptr<clients::SimClient> sim_;
  std::unique_ptr<clients::RewardClient> rewards_;
  std::unique_ptr<dds::Writer<msg::Observation>> resend_;
  std::optional<msg::Observation> latest_;
};

}  // namespace

void BindSim(py::module_& m) {
  py::class_<Sim>(m, "SimClient",
                  "drives one environment (source PREFIX/i) of a running tevir-sim bridge; "
                  "with rewards=True also waits for the Reward tevir-server gives each step")
      .def(py::init<const std::string&, uint32_t, const std::string&, const std::string&,
                    const std::string&, const std::string&, const std::string&, bool>(),
           py::arg("source") = "sim/0", py::arg("domain") = 0, py::arg("tag") = "",
           py::arg("interface") = "lo", py::arg("keystore") = "", py::arg("enclave") = "",
           py::arg("topic_prefix") = "tevir/", py::arg("rewards") = true)
      .def_property_readonly("source", &Sim::source)
      .def_property_readonly("episode", &Sim::episode, "the current episode's number")
      .def_property_readonly("latest_step", &Sim::step, "the step of the latest observation")
      .def("wait_for_bridge", &Sim::WaitForBridge, py::arg("timeout") = 30.0,
           "waits until the bridge serves this source both ways; raises TimeoutError")
      .def("wait_for_server", &Sim::WaitForServer, py::arg("timeout") = 30.0,
           "waits for a reward server's heartbeat; raises TimeoutError")
      .def("reset", &Sim::Reset, py::arg("task"), py::arg("seed") = 0, py::arg("max_steps") = 0,
           py::arg("text") = "", py::arg("timeout") = 30.0,
           "starts an episode and returns its step-0 observation as a dict: source, episode, "
           "step, last, state, views {name: H×W×3 uint8}, success, sparse, shaped, "
           "expert_action. Raises StatusError (the bridge's SimStatus) or TimeoutError")
      .def("step", &Sim::Step, py::arg("action"), py::arg("timeout") = 30.0,
           "applies an action (dx, dy, dz, gripper in [-1, 1]) and returns the next observation")
      .def("reward", &Sim::RewardOfLatest, py::arg("timeout") = 30.0, py::arg("busy_retries") = 20,
           "waits for the server's Reward of the latest observation, sending it again after a "
           "BUSY answer; raises StatusError or TimeoutError")
      .def("close", &Sim::Close, "stops the client (also when it is garbage-collected)");
}

}  // namespace tevir::python
