#pragma once
// RAII wrapper around an in-process SUMO simulation (libsumo), headless.
//
// libsumo keeps ONE simulation per process in global state: a second Simulation::start silently
// replaces the first, and threads sharing libsumo crash. SumoSession therefore refuses to start
// while another SumoSession is alive in the process (SimError), and must only be used from one
// thread. Parallel runs need separate processes. close() followed by a new SumoSession in the
// same process works and is deterministic.
//
// Every call into libsumo made through this API converts libsumo::TraCIException into SimError.
#include <atomic>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "sim/geometry.hpp"
#include "sim/sim_error.hpp"

namespace mhgame::sim {

struct SumoOptions {
  std::string netFile;                       // required
  std::vector<std::string> routeFiles;       // optional
  std::vector<std::string> additionalFiles;  // optional
  int seed = 42;                             // always passed as --seed
  double stepLength = 0.1;                   // s
  double begin = 0.0;                        // s
  std::string fcdOutput;                     // "" = none; else --fcd-output with accelerations
  std::string collisionOutput;               // "" = none; else --collision-output
  std::string logFile;                       // "" = SUMO's messages go to stdout/stderr; else --log
  double lateralResolution = 0.0;            // > 0: --lateral-resolution (sublane model)
  std::vector<std::string> extraArgs;        // appended verbatim
};

/// The sumo command line used for the options (also what SumoSession passes to libsumo):
/// sumo -n NET [-r ROUTES] [-a ADD] --seed N --step-length DT --begin T
///      --collision.action warn --collision.mingap-factor 0 --time-to-teleport -1
///      --no-step-log true --duration-log.disable true [--fcd-output F --fcd-output.acceleration
///      --precision 6] [--collision-output F] [--log F] [--lateral-resolution R] EXTRA...
std::vector<std::string> sumoCommandLine(const SumoOptions& opts);

/// A collision as SUMO reports it.
struct SumoCollision {
  std::string collider;
  std::string victim;
  std::string type;  // "collision", "frontal", "side", ...
  std::string lane;
  double time = 0.0;
};

/// De-duplicates SUMO's per-step collision list: under --collision.action warn SUMO repeats a
/// record every step while the pair overlaps. update() returns only the pairs that were not
/// colliding in the previous step (a pair that separates and collides again counts again).
class CollisionDeduplicator {
 public:
  std::vector<SumoCollision> update(const std::vector<SumoCollision>& thisStep);
  std::size_t distinctCount() const { return total_; }

 private:
  std::set<std::pair<std::string, std::string>> previous_;
  std::size_t total_ = 0;
};

enum class VehicleStatus {
  kRunning,  // on the network
  kPending,  // added or loaded but not inserted yet (insertion was unsafe or delayed)
  kAbsent,   // unknown, arrived, or removed
};

class SumoSession {
 public:
  /// Checks the input files, then starts SUMO. Throws SimError: kInput for a missing or invalid
  /// file (message names it), kRuntime if another session is active or SUMO fails otherwise.
  explicit SumoSession(const SumoOptions& opts);
  ~SumoSession();
  SumoSession(const SumoSession&) = delete;
  SumoSession& operator=(const SumoSession&) = delete;
  SumoSession(SumoSession&&) = delete;
  SumoSession& operator=(SumoSession&&) = delete;

  /// True while a SumoSession is open in this process.
  static bool active();

  /// Advances by one step of stepLength().
  void step();
  /// Steps until time() >= t (within half a step).
  void stepUntil(double t);
  double time() const;
  double stepLength() const { return stepLength_; }
  const std::vector<std::string>& commandLine() const { return cmd_; }
  bool isOpen() const { return open_; }
  /// Closes SUMO (writes and closes its output files). Idempotent; the destructor calls it.
  void close();

  VehicleStatus vehicleStatus(const std::string& id) const;
  /// Throws SimError (kRuntime) naming the vehicle and what it is doing ("pending", "absent")
  /// unless it is running. `context` is prefixed to the message.
  void requireRunning(const std::string& id, const std::string& context = "") const;
  /// libsumo::Vehicle::add with a route defined in the route files. Throws SimError (kInput)
  /// for an unknown route or type.
  void addVehicle(const std::string& id, const std::string& routeId, const std::string& typeId,
                  const std::string& departLane = "best", const std::string& departPos = "base",
                  const std::string& departSpeed = "0");
  /// libsumo::Route::add; throws SimError (kInput) naming the edges if they do not form a route.
  void addRoute(const std::string& routeId, const std::vector<std::string>& edges);
  /// Hands a vehicle to the client: speed mode 0 and lane-change mode 0 (SUMO's own car
  /// following and lane changing off), as moveTo needs.
  void takeControl(const std::string& id);
  /// Commands the vehicle's centre pose for the next step: moveToXY(id, "", -1, front-bumper x,
  /// y, navigation angle, keepRoute 2). The new pose is visible after step(). If speed >= 0 it is
  /// also passed to setSpeed; after a moveToXY SUMO reports the displacement per step as the
  /// speed anyway (in its lane-length units, see VehicleInfo::sumoSpeed).
  void moveTo(const std::string& id, const Pose& centre, double length, double speed = -1.0);
  /// Steps until the vehicle is running (at most maxSeconds); throws SimError (kRuntime) "never
  /// inserted" otherwise. SUMO silently keeps a vehicle with an unsafe depart speed pending.
  void waitForInsertion(const std::string& id, double maxSeconds);
  /// Vehicles that arrived (left the network) in the last step.
  std::vector<std::string> arrivedLastStep() const;
  /// SUMO's collision list of the last step (not de-duplicated).
  std::vector<SumoCollision> collisionsLastStep() const;
  /// Ids of the vehicles on the network.
  std::vector<std::string> vehicleIds() const;

 private:
  static std::atomic<bool> active_;
  std::vector<std::string> cmd_;
  double stepLength_ = 0.1;
  bool open_ = false;
};

/// Runs f(), converting libsumo::TraCIException into SimError(kRuntime, context + ": " + what).
/// Use it for libsumo calls made outside SumoSession (e.g. the scene reader).
template <class F>
auto sumoCall(const std::string& context, F&& f) -> decltype(f());

}  // namespace mhgame::sim

#include "sim/sumo_session_inl.hpp"
