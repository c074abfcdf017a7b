#pragma once

// The Simbody contact pieces the backend installs in place of Simbody's own (docs/ENGINES.md): two
// contact trackers that visit only the contact region and the elastic-foundation force with smooth
// friction. Each is in its own file; the backend adopts the returned objects (Simbody owns them).

#include <Simbody.h>

namespace nbvgrasp::backends::simbody_detail {

/// Half-space against triangle mesh (flat_half_space_mesh_tracker.cpp).
SimTK::ContactTracker* new_flat_half_space_mesh_tracker();
/// Triangle mesh against triangle mesh, local to the contact region (local_mesh_mesh_tracker.cpp);
/// `flat_trees`: the tracker's own flat OBB trees instead of Simbody's.
SimTK::ContactTracker* new_local_mesh_mesh_tracker(bool flat_trees);
/// Elastic-foundation force with linear-near-zero friction and rolling resistance `rolling` (m)
/// (foundation_contact_force.cpp).
SimTK::ContactForceGenerator* new_foundation_contact_force(double rolling);

}  // namespace nbvgrasp::backends::simbody_detail
