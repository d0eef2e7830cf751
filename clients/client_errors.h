#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "idl/messages.h"

namespace tevir::clients {

/// A peer answered a request with a status other than OK: the reward server (a Reward with a
/// status such as BAD_IMAGE or PLAN_FAILED) or the sim bridge (a SimStatus). `status()` is the
/// wire code, `what()` says which request and carries the peer's message.
class StatusError : public std::runtime_error {
 public:
  StatusError(msg::Status status, std::string peer_message, const std::string& what)
      : std::runtime_error(what), status_(status), peer_message_(std::move(peer_message)) {}
  msg::Status status() const { return status_; }
  /// The peer's own message (Reward.message or SimStatus.message).
  const std::string& peer_message() const { return peer_message_; }

 private:
  msg::Status status_;
  std::string peer_message_;
};

/// No answer arrived within the caller's timeout (no server or bridge running, a wrong domain,
/// tag or topic prefix, or a peer that is overloaded).
class TimeoutError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace tevir::clients
