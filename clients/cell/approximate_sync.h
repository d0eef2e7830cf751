#pragma once

// Synchronising unsynchronised cameras: the ApproximateTime policy of ROS's message_filters
// (../shared/reference/ros2-interop.md, "Synchronising several cameras"), written from its
// documented rules. It emits sets of exactly one message per topic, chosen by header stamps to
// make each set's time spread small; a message is used at most once, sets never cross, and the
// output depends on the stamps alone, not on how messages of different topics interleave in
// arrival (within a topic they must come in stamp order).

#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

namespace tevir::cell {

struct SyncParams {
  /// Messages kept per topic; one more drops the topic's oldest and cancels the set being built.
  int queue_size = 10;
  /// Sets whose stamps spread more than this are never emitted (ns).
  int64_t max_interval_ns = 100'000'000;
  /// Weighs newer sets down: a set later by d must be tighter by d * age_penalty to win (the
  /// ROS 2 default, 0.1).
  double age_penalty = 0.1;
  /// Per topic: the least gap between two of its stamps (ns), 0 if unknown. A known gap lets a
  /// set be proven best, and emitted, before the next message of a slow topic arrives.
  std::vector<int64_t> min_gap_ns;
};

/// The synchroniser over `topics` topics of messages T; `stamp(T)` gives a message's stamp (ns).
/// Not thread-safe.
template <typename T>
class ApproximateSync {
 public:
  using SetCallback = std::function<void(std::vector<T>&&)>;
  using DropCallback = std::function<void(int topic, T&&)>;

  /// `on_set` gets each set (index = topic); `on_drop` each message that will never be in a set.
  ApproximateSync(int topics, SyncParams params, std::function<int64_t(const T&)> stamp,
                  SetCallback on_set, DropCallback on_drop = {})
      : params_(std::move(params)),
        stamp_(std::move(stamp)),
        on_set_(std::move(on_set)),
        on_drop_(std::move(on_drop)),
        queues_(static_cast<size_t>(topics)),
        past_(static_cast<size_t>(topics)),
        dropped_since_set_(static_cast<size_t>(topics), false) {
    params_.min_gap_ns.resize(static_cast<size_t>(topics), 0);
  }

  /// Adds a message of `topic`. Its stamp must not be older than the topic's previous one
  /// (the caller refuses such messages).
  void Add(int topic, T message) {
    const size_t i = static_cast<size_t>(topic);
    queues_[i].push_back(std::move(message));
    if (queues_[i].size() == 1) {
      ++non_empty_;
      if (non_empty_ == queues_.size()) Process();
    }
    if (queues_[i].size() + past_[i].size() > static_cast<size_t>(params_.queue_size)) {
      // Too many waiting on this topic: abandon the set being built, drop the topic's oldest.
      RestorePast();
      Drop(i, PopFront(i));
      dropped_since_set_[i] = true;
      if (pivot_ >= 0) {
        pivot_ = -1;
        Process();
      }
    }
  }

  /// Messages waiting on `topic` (not yet in a set nor dropped).
  size_t pending(int topic) const {
    const size_t i = static_cast<size_t>(topic);
    return queues_[i].size() + past_[i].size();
  }

 private:
  static constexpr int64_t kNever = std::numeric_limits<int64_t>::min();

  int64_t FrontStamp(size_t i) const { return stamp_(queues_[i].front()); }

  T PopFront(size_t i) {
    T m = std::move(queues_[i].front());
    queues_[i].pop_front();
    if (queues_[i].empty()) --non_empty_;
    return m;
  }
  void MoveFrontToPast(size_t i) { past_[i].push_back(PopFront(i)); }
  void Drop(size_t i, T&& m) {
    if (on_drop_) on_drop_(static_cast<int>(i), std::move(m));
  }

  // Puts the messages set aside while searching back at the front of their queues.
  void RestorePast() {
    for (size_t i = 0; i < queues_.size(); ++i) RestorePast(i, past_[i].size());
  }
  void RestorePast(size_t i, size_t n) {
    for (; n > 0; --n) {
      if (queues_[i].empty()) ++non_empty_;
      queues_[i].push_front(std::move(past_[i].back()));
      past_[i].pop_back();
    }
  }

  // The earliest and the latest front stamps, and their topics. With `virtual_fronts`, an
  // empty queue counts as its earliest possible next stamp (never before the pivot).
  void Span(bool virtual_fronts, size_t* start_i, int64_t* start, size_t* end_i,
            int64_t* end) const {
    *start = std::numeric_limits<int64_t>::max();
    *end = kNever;
    for (size_t i = 0; i < queues_.size(); ++i) {
      int64_t t;
      if (!queues_[i].empty()) {
        t = FrontStamp(i);
      } else if (virtual_fronts) {
        t = stamp_(past_[i].back()) + params_.min_gap_ns[i];
        if (t < pivot_stamp_) t = pivot_stamp_;
      } else {
        continue;
      }
      if (t < *start) *start = t, *start_i = i;
      if (t >= *end) *end = t, *end_i = i;  // ties: the last topic ends the set
    }
  }

  // A candidate ending at `end` cannot beat the best one if it is later by more than the
  // penalised difference of the starts.
  bool NotBetter(int64_t end, int64_t start) const {
    return static_cast<double>(end - candidate_end_) * (1.0 + params_.age_penalty) >=
           static_cast<double>(start - candidate_start_);
  }

  void TakeCandidate(int64_t start, int64_t end) {
    // The fronts become the best set so far; whatever was set aside before them is dropped.
    for (size_t i = 0; i < queues_.size(); ++i) {
      for (T& m : past_[i]) Drop(i, std::move(m));
      past_[i].clear();
    }
    candidate_start_ = start;
    candidate_end_ = end;
  }

  void Emit() {
    // The candidate is the oldest message of each topic once the set-aside ones are back.
    RestorePast();
    std::vector<T> set;
    set.reserve(queues_.size());
    for (size_t i = 0; i < queues_.size(); ++i) set.push_back(PopFront(i));
    pivot_ = -1;
    for (size_t i = 0; i < queues_.size(); ++i) dropped_since_set_[i] = false;
    on_set_(std::move(set));
  }

  void Process() {
    while (non_empty_ == queues_.size()) {
      size_t start_i = 0, end_i = 0;
      int64_t start = 0, end = 0;
      Span(false, &start_i, &start, &end_i, &end);
      // A drop only disqualifies its topic as the pivot of the next candidate.
      for (size_t i = 0; i < queues_.size(); ++i) {
        if (i != end_i) dropped_since_set_[i] = false;
      }
      if (pivot_ < 0) {
        if (end - start > params_.max_interval_ns || dropped_since_set_[end_i]) {
          Drop(start_i, PopFront(start_i));
          continue;
        }
        TakeCandidate(start, end);
        pivot_ = static_cast<int>(end_i);
        pivot_stamp_ = end;
        MoveFrontToPast(start_i);
      } else {
        if (!NotBetter(end, start)) TakeCandidate(start, end);
        MoveFrontToPast(start_i);
      }
      if (static_cast<int>(start_i) == pivot_) {
        Emit();  // every set containing the pivot's message has been looked at
      } else if (NotBetter(end, pivot_stamp_)) {
        Emit();  // any later set spans [pivot, end] at least: this one is best
      } else if (non_empty_ < queues_.size()) {
        ProveWithGaps();
      }
    }
  }

  // With some queues empty, tries to prove the candidate best by assuming each empty topic's
  // next message comes as early as its minimum gap allows; undoes the assumed moves if not.
  void ProveWithGaps() {
    std::vector<size_t> moved(queues_.size(), 0);
    while (true) {
      size_t start_i = 0, end_i = 0;
      int64_t start = 0, end = 0;
      Span(true, &start_i, &start, &end_i, &end);
      if (NotBetter(end, pivot_stamp_)) {
        Emit();
        return;
      }
      if (!NotBetter(end, start)) {
        for (size_t i = 0; i < queues_.size(); ++i) RestorePast(i, moved[i]);
        return;
      }
      if (queues_[start_i].empty()) {  // cannot happen with the pivot's stamp the earliest
        for (size_t i = 0; i < queues_.size(); ++i) RestorePast(i, moved[i]);
        return;
      }
      MoveFrontToPast(start_i);
      ++moved[start_i];
    }
  }

  SyncParams params_;
  std::function<int64_t(const T&)> stamp_;
  SetCallback on_set_;
  DropCallback on_drop_;
  std::vector<std::deque<T>> queues_;
  std::vector<std::vector<T>> past_;  ///< looked at, after the candidate, while searching
  std::vector<bool> dropped_since_set_;
  size_t non_empty_ = 0;
  int pivot_ = -1;  ///< the topic whose message ends the candidate; -1: no candidate
  int64_t pivot_stamp_ = 0;
  int64_t candidate_start_ = 0, candidate_end_ = 0;
};

}  // namespace tevir::cell
