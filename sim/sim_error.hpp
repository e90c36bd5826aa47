#pragma once
// The co-simulator's error type. Every libsumo exception and every bad input (missing file, bad
// route, unknown vehicle) crossing mhgame::sim's API is turned into a SimError with a message
// that names the file or the vehicle.
#include <stdexcept>
#include <string>

namespace mhgame::sim {

class SimError : public std::runtime_error {
 public:
  enum class Kind {
    kInput,    // bad or missing input: network, route, config values (exit code 2)
    kRuntime,  // a fault during the run: SUMO exception, vehicle vanished, never inserted (exit 1)
  };
  SimError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }
  /// The process exit code the command line should use for this error.
  int exitCode() const { return kind_ == Kind::kInput ? 2 : 1; }

 private:
  Kind kind_;
};

}  // namespace mhgame::sim
