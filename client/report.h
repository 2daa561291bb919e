// Human-readable summaries printed by the CLI on stdout.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "core/pipeline.h"
#include "hexmesh/v1/mesh.pb.h"

namespace hexmesh::cli {

// The quality table of `hexmesh mesh`: counts, eps_t, eps_g, scaled Jacobian, materials,
// stage times, warnings (incl. lost volume by body) and the files written. wall_seconds > 0:
// the run's wall time, printed under the stage total (less than it when stages overlapped).
void PrintQualityTable(std::ostream& out, const v1::QualityReport& report,
                       const std::vector<std::string>& written, double wall_seconds = 0.0);

// The summary of `hexmesh recognize`: planes and divisions per axis, blocks, lost volume.
// figures_known false (a DRM from MeshService.Recognize, which returns the DRM alone): the
// merged-plane count and lost volumes are not known and not printed as figures.
void PrintDrmSummary(std::ostream& out, const std::string& name, const Recognition& recognition,
                     const std::string& written, bool figures_known = true);

}  // namespace hexmesh::cli
