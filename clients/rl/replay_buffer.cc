#include "clients/rl/replay_buffer.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "base/check.h"

namespace tevir::rl {
namespace {

constexpr char kMagic[8] = {'t', 'e', 'v', 'i', 'r', 'R', 'B', '1'};

template <typename T>
void Write(std::ofstream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

template <typename T>
T Read(std::ifstream& in) {
  T v{};
  in.read(reinterpret_cast<char*>(&v), sizeof(T));
  return v;
}

void CopyRow(std::vector<float>& to, int64_t row, int dim, const std::vector<double>& from,
             const char* what) {
  TEVIR_THROW_UNLESS(static_cast<int>(from.size()) == dim, "replay ", what, " has ", from.size(),
                     " values, the buffer takes ", dim);
  for (int i = 0; i < dim; ++i) {
    TEVIR_THROW_UNLESS(std::isfinite(from[i]), "replay ", what, "[", i, "] is not finite");
    to[row * dim + i] = static_cast<float>(from[i]);
  }
}

}  // namespace

ReplayBuffer::ReplayBuffer(int64_t capacity, int state_dim, int action_dim)
    : capacity_(capacity), state_dim_(state_dim), action_dim_(action_dim) {
  TEVIR_THROW_UNLESS(capacity >= 1 && state_dim >= 1 && action_dim >= 1,
                     "replay buffer sizes must be positive (capacity ", capacity, ")");
  state_.resize(capacity * state_dim);
  next_state_.resize(capacity * state_dim);
  action_.resize(capacity * action_dim);
  reward_.resize(capacity);
  discount_.resize(capacity);
}

void ReplayBuffer::Add(const std::vector<double>& state, const std::vector<double>& action,
                       double reward, const std::vector<double>& next_state, double discount) {
  TEVIR_THROW_UNLESS(std::isfinite(reward) && std::isfinite(discount),
                     "replay reward and discount must be finite (", reward, ", ", discount, ")");
  CopyRow(state_, next_, state_dim_, state, "state");
  CopyRow(next_state_, next_, state_dim_, next_state, "next state");
  CopyRow(action_, next_, action_dim_, action, "action");
  reward_[next_] = static_cast<float>(reward);
  discount_[next_] = static_cast<float>(discount);
  next_ = (next_ + 1) % capacity_;
  if (size_ < capacity_) ++size_;
}

Batch ReplayBuffer::Sample(int batch, double reward_scale, std::mt19937_64& rng) const {
  TEVIR_THROW_UNLESS(size_ > 0, "cannot sample an empty replay buffer");
  Batch b;
  b.size = batch;
  b.state.resize(static_cast<size_t>(batch) * state_dim_);
  b.next_state.resize(b.state.size());
  b.action.resize(static_cast<size_t>(batch) * action_dim_);
  b.reward.resize(batch);
  b.discount.resize(batch);
  std::uniform_int_distribution<int64_t> pick(0, size_ - 1);
  for (int i = 0; i < batch; ++i) {
    const int64_t j = pick(rng);
    std::memcpy(&b.state[i * state_dim_], &state_[j * state_dim_], state_dim_ * sizeof(float));
    std::memcpy(&b.next_state[i * state_dim_], &next_state_[j * state_dim_],
                state_dim_ * sizeof(float));
    std::memcpy(&b.action[i * action_dim_], &action_[j * action_dim_], action_dim_ * sizeof(float));
    b.reward[i] = static_cast<float>(reward_[j] * reward_scale);
    b.discount[i] = discount_[j];
  }
  return b;
}

void ReplayBuffer::Save(const std::string& path) const {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    TEVIR_THROW_UNLESS(out.good(), "cannot write '", tmp, "'");
    out.write(kMagic, sizeof(kMagic));
    Write(out, capacity_);
    Write(out, static_cast<int32_t>(state_dim_));
    Write(out, static_cast<int32_t>(action_dim_));
    Write(out, size_);
    Write(out, next_);
    for (const std::vector<float>* v : {&state_, &action_, &reward_, &next_state_, &discount_}) {
      out.write(reinterpret_cast<const char*>(v->data()),
                static_cast<std::streamsize>(v->size() * sizeof(float)));
    }
    TEVIR_THROW_UNLESS(out.good(), "writing '", tmp, "' failed");
  }
  std::filesystem::rename(tmp, path);
}

void ReplayBuffer::Load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  TEVIR_THROW_UNLESS(in.good(), "cannot read replay buffer '", path, "'");
  char magic[8];
  in.read(magic, sizeof(magic));
  TEVIR_THROW_UNLESS(in.good() && std::memcmp(magic, kMagic, sizeof(kMagic)) == 0, "'", path,
                     "' is not a tevir replay buffer");
  const auto capacity = Read<int64_t>(in);
  const auto state_dim = Read<int32_t>(in);
  const auto action_dim = Read<int32_t>(in);
  TEVIR_THROW_UNLESS(capacity == capacity_ && state_dim == state_dim_ && action_dim == action_dim_,
                     "'", path, "' holds a buffer of capacity ", capacity, ", state ", state_dim,
                     ", action ", action_dim, "; this run's is ", capacity_, ", ", state_dim_, ", ",
                     action_dim_);
  const auto size = Read<int64_t>(in);
  const auto next = Read<int64_t>(in);
  TEVIR_THROW_UNLESS(size >= 0 && size <= capacity_ && next >= 0 && next < capacity_, "'", path,
                     "' has a corrupt header");
  for (std::vector<float>* v : {&state_, &action_, &reward_, &next_state_, &discount_}) {
    in.read(reinterpret_cast<char*>(v->data()),
            static_cast<std::streamsize>(v->size() * sizeof(float)));
  }
  TEVIR_THROW_UNLESS(in.good(), "'", path, "' is truncated");
  size_ = size;
  next_ = next;
}

}  // namespace tevir::rl
