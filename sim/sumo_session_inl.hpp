#pragma once
// Template part of sim/sumo_session.hpp (needs libsumo's exception type).
#include <libsumo/libsumo.h>

namespace mhgame::sim {

template <class F>
auto sumoCall(const std::string& context, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const libsumo::TraCIException& ex) {
    throw SimError(SimError::Kind::kRuntime, context + ": " + ex.what());
  }
}

}  // namespace mhgame::sim
