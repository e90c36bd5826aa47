// SumoSession: starting, stepping and closing libsumo, with errors turned into SimError.
#include "sim/sumo_session.hpp"

#include <libsumo/libsumo.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

namespace mhgame::sim {
namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ",") + x;
  return s;
}

void requireFile(const std::string& path, const std::string& what) {
  if (path.empty()) throw SimError(SimError::Kind::kInput, what + ": no file given");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw SimError(SimError::Kind::kInput,
                   what + " '" + path + "' does not exist or is not a file");
  }
}

void requireOutputDir(const std::string& path, const std::string& what) {
  if (path.empty()) return;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
    throw SimError(SimError::Kind::kInput,
                   what + " '" + path + "': directory '" + parent.string() + "' does not exist");
  }
}

}  // namespace

std::atomic<bool> SumoSession::active_{false};

std::vector<std::string> sumoCommandLine(const SumoOptions& o) {
  std::vector<std::string> c = {"sumo", "-n", o.netFile};
  if (!o.routeFiles.empty()) c.insert(c.end(), {"-r", join(o.routeFiles)});
  if (!o.additionalFiles.empty()) c.insert(c.end(), {"-a", join(o.additionalFiles)});
  c.insert(c.end(),
           {"--seed", std::to_string(o.seed), "--step-length", fmt(o.stepLength), "--begin",
            fmt(o.begin), "--collision.action", "warn", "--collision.mingap-factor", "0",
            "--time-to-teleport", "-1", "--no-step-log", "true", "--duration-log.disable", "true"});
  if (!o.fcdOutput.empty()) {
    c.insert(c.end(), {"--fcd-output", o.fcdOutput, "--fcd-output.acceleration", "true",
                       "--precision", "6"});
  }
  if (!o.collisionOutput.empty()) c.insert(c.end(), {"--collision-output", o.collisionOutput});
  if (!o.logFile.empty()) c.insert(c.end(), {"--log", o.logFile});
  if (o.lateralResolution > 0.0)
    c.insert(c.end(), {"--lateral-resolution", fmt(o.lateralResolution)});
  c.insert(c.end(), o.extraArgs.begin(), o.extraArgs.end());
  return c;
}

std::vector<SumoCollision> CollisionDeduplicator::update(const std::vector<SumoCollision>& now) {
  std::set<std::pair<std::string, std::string>> current;
  std::vector<SumoCollision> fresh;
  for (const SumoCollision& c : now) {
    const auto key = std::minmax(c.collider, c.victim);
    const std::pair<std::string, std::string> k{key.first, key.second};
    if (!current.insert(k).second) continue;  // repeated within this step
    if (previous_.count(k) == 0) fresh.push_back(c);
  }
  previous_ = std::move(current);
  total_ += fresh.size();
  return fresh;
}

SumoSession::SumoSession(const SumoOptions& opts) {
  if (!(opts.stepLength > 0.0) || !std::isfinite(opts.stepLength)) {
    throw SimError(SimError::Kind::kInput,
                   "step length must be positive, got " + fmt(opts.stepLength));
  }
  // SUMO reads its file options as comma-separated lists: a comma inside a path would split it.
  const auto noComma = [](const std::string& path, const char* what) {
    if (path.find(',') != std::string::npos)
      throw SimError(SimError::Kind::kInput,
                     std::string(what) + " '" + path +
                         "' has a comma, which SUMO takes as a separator between file names: "
                         "rename the file or folder");
  };
  noComma(opts.netFile, "network file");
  for (const std::string& r : opts.routeFiles) noComma(r, "route file");
  for (const std::string& a : opts.additionalFiles) noComma(a, "additional file");
  noComma(opts.fcdOutput, "fcd output");
  noComma(opts.collisionOutput, "collision output");
  noComma(opts.logFile, "SUMO log file");
  requireFile(opts.netFile, "network file");
  for (const std::string& r : opts.routeFiles) requireFile(r, "route file");
  for (const std::string& a : opts.additionalFiles) requireFile(a, "additional file");
  requireOutputDir(opts.fcdOutput, "fcd output");
  requireOutputDir(opts.collisionOutput, "collision output");
  requireOutputDir(opts.logFile, "log file");
  bool expected = false;
  if (!active_.compare_exchange_strong(expected, true)) {
    throw SimError(SimError::Kind::kRuntime,
                   "a SUMO simulation is already running in this process (libsumo allows one)");
  }
  cmd_ = sumoCommandLine(opts);
  stepLength_ = opts.stepLength;
  try {
    libsumo::Simulation::start(cmd_);
  } catch (const std::exception& ex) {
    active_ = false;
    try {
      if (libsumo::Simulation::isLoaded()) libsumo::Simulation::close();
    } catch (...) {
    }
    throw SimError(SimError::Kind::kInput, "SUMO failed to load network '" + opts.netFile +
                                               "' with routes '" + join(opts.routeFiles) +
                                               "': " + ex.what());
  }
  open_ = true;
}

SumoSession::~SumoSession() {
  try {
    close();
  } catch (...) {
  }
}

bool SumoSession::active() {
  return active_.load();
}

void SumoSession::close() {
  if (!open_) return;
  open_ = false;
  active_ = false;
  sumoCall("closing SUMO", [] { libsumo::Simulation::close(); });
}

void SumoSession::step() {
  if (!open_) throw SimError(SimError::Kind::kRuntime, "SUMO session is closed");
  try {
    libsumo::Simulation::step();
  } catch (const std::exception& ex) {
    std::string when;
    try {
      when = " at t = " + fmt(libsumo::Simulation::getTime());
    } catch (...) {
    }
    throw SimError(SimError::Kind::kRuntime, "SUMO step" + when + " failed: " + ex.what());
  }
}

void SumoSession::stepUntil(double t) {
  while (time() < t - 0.5 * stepLength_) step();
}

double SumoSession::time() const {
  return sumoCall("reading the time", [] { return libsumo::Simulation::getTime(); });
}

VehicleStatus SumoSession::vehicleStatus(const std::string& id) const {
  return sumoCall("vehicle '" + id + "'", [&] {
    const std::vector<std::string> ids = libsumo::Vehicle::getIDList();
    if (std::find(ids.begin(), ids.end(), id) != ids.end()) return VehicleStatus::kRunning;
    const std::vector<std::string> pending = libsumo::Simulation::getPendingVehicles();
    if (std::find(pending.begin(), pending.end(), id) != pending.end())
      return VehicleStatus::kPending;
    return VehicleStatus::kAbsent;
  });
}

void SumoSession::requireRunning(const std::string& id, const std::string& context) const {
  const VehicleStatus st = vehicleStatus(id);
  if (st == VehicleStatus::kRunning) return;
  const std::string pre = context.empty() ? "" : context + ": ";
  if (st == VehicleStatus::kPending) {
    throw SimError(
        SimError::Kind::kRuntime,
        pre + "vehicle '" + id + "' is not inserted yet (pending) at t = " + fmt(time()));
  }
  throw SimError(SimError::Kind::kRuntime, pre + "vehicle '" + id +
                                               "' is not in the simulation at t = " + fmt(time()) +
                                               " (arrived, removed or never added)");
}

void SumoSession::addVehicle(const std::string& id, const std::string& routeId,
                             const std::string& typeId, const std::string& departLane,
                             const std::string& departPos, const std::string& departSpeed) {
  try {
    libsumo::Vehicle::add(id, routeId, typeId, "now", departLane, departPos, departSpeed);
  } catch (const libsumo::TraCIException& ex) {
    throw SimError(SimError::Kind::kInput, "cannot add vehicle '" + id + "' on route '" + routeId +
                                               "' with type '" + typeId + "': " + ex.what());
  }
}

void SumoSession::addRoute(const std::string& routeId, const std::vector<std::string>& edges) {
  try {
    libsumo::Route::add(routeId, edges);
  } catch (const libsumo::TraCIException& ex) {
    throw SimError(SimError::Kind::kInput,
                   "route '" + routeId + "' with edges '" + join(edges) + "': " + ex.what());
  }
}

void SumoSession::takeControl(const std::string& id) {
  sumoCall("taking control of vehicle '" + id + "'", [&] {
    libsumo::Vehicle::setSpeedMode(id, 0);
    libsumo::Vehicle::setLaneChangeMode(id, 0);
  });
}

void SumoSession::moveTo(const std::string& id, const Pose& centre, double length, double speed) {
  const SumoPose p = toSumoPose(centre, length);
  sumoCall("moving vehicle '" + id + "'", [&] {
    libsumo::Vehicle::moveToXY(id, "", -1, p.x, p.y, p.angleDeg, 2);
    if (speed >= 0.0) libsumo::Vehicle::setSpeed(id, speed);
  });
}

void SumoSession::waitForInsertion(const std::string& id, double maxSeconds) {
  const double tEnd = time() + maxSeconds;
  VehicleStatus st = vehicleStatus(id);
  while (st != VehicleStatus::kRunning && time() < tEnd - 0.5 * stepLength_) {
    step();
    st = vehicleStatus(id);
  }
  if (st == VehicleStatus::kRunning) return;
  if (st == VehicleStatus::kAbsent) {
    throw SimError(SimError::Kind::kRuntime,
                   "vehicle '" + id + "' is neither running nor pending after " + fmt(maxSeconds) +
                       " s (never added, or it already left)");
  }
  throw SimError(
      SimError::Kind::kRuntime,
      "vehicle '" + id + "' was never inserted within " + fmt(maxSeconds) +
          " s (SUMO keeps a vehicle pending while its depart position or speed is unsafe)");
}

std::vector<std::string> SumoSession::arrivedLastStep() const {
  return sumoCall("arrived vehicles", [] { return libsumo::Simulation::getArrivedIDList(); });
}

std::vector<SumoCollision> SumoSession::collisionsLastStep() const {
  return sumoCall("collisions", [] {
    std::vector<SumoCollision> out;
    const double t = libsumo::Simulation::getTime();
    for (const libsumo::TraCICollision& c : libsumo::Simulation::getCollisions()) {
      out.push_back({c.collider, c.victim, c.type, c.lane, t});
    }
    return out;
  });
}

std::vector<std::string> SumoSession::vehicleIds() const {
  return sumoCall("vehicle list", [] { return libsumo::Vehicle::getIDList(); });
}

}  // namespace mhgame::sim
