#pragma once
#include "core/mesh/mesh.h"
#include "core/sim/scene.h"

namespace glint {

// An icosphere (subdivided icosahedron) of the given radius, centred at the origin.
Mesh MakeIcosphere(int subdivisions, double radius);
// An icosphere with radial bumps r = R (1 + a sin(f theta) cos(f phi)).
Mesh MakeBumpySphere(int subdivisions, double radius, double amplitude, int frequency);
// A square relief in the z = 0 plane facing +z: a deep dent and a tall ridge that
// shadow their surroundings. `resolution` vertices per side.
Mesh MakeConcaveRelief(int resolution, double half_size);
// The mesh a scene asks for (normals computed, cleaned).
Mesh BuildSceneMesh(const MeshSpec& spec);

}  // namespace glint
