#pragma once

// sim::AssemblyRecording -> learning::ContactDemonstration (sim may not
// depend on learning, so the conversion lives with the tests).

#include "pbd/learning/contact.hpp"
#include "pbd/sim/assembly.hpp"

namespace pbd::test {

inline learning::ObjectTrack to_track(const sim::TrackedObject& o) {
  return {o.id, o.model, learning::Polyhedron::make(o.id, o.shape.vertices, o.shape.faces), o.poses};
}

inline learning::ContactDemonstration to_demonstration(const sim::AssemblyRecording& r) {
  learning::ContactDemonstration d{r.stamps_s, to_track(r.moved), {}};
  for (const auto& e : r.environment) d.environment.push_back(to_track(e));
  return d;
}

}  // namespace pbd::test
