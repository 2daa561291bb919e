#include "client/report.h"

#include <algorithm>
#include <cstdio>
#include <string>

namespace hexmesh::cli {
namespace {

std::string Fmt(const char* format, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

std::string G(double v) { return Fmt("%.6g", v); }

std::string Pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

std::string PadLeft(std::string s, std::size_t width) {
  if (s.size() < width) s.insert(0, width - s.size(), ' ');
  return s;
}

void PrintLost(std::ostream& out, const std::string& body, double exact, double drm) {
  const double pct = exact > 0.0 ? 100.0 * (exact - drm) / exact : 0.0;
  out << "  lost volume: body '" << body << "' " << G(exact) << " -> " << G(drm) << " ("
      << Fmt("%.3g", pct) << "%)\n";
}

}  // namespace

void PrintQualityTable(std::ostream& out, const v1::QualityReport& r, const std::vector<std::string>& written,
                       double wall_seconds) {
  const v1::ScaledJacobianStats& sj = r.scaled_jacobian();
  out << "mesh: " << (r.name().empty() ? std::string("(unnamed)") : r.name()) << "\n";
  out << "  nodes            " << r.nodes() << "\n";
  out << "  hexes            " << r.hexes() << "\n";
  out << "  boundary quads   " << r.boundary_quads() << "\n";
  out << "  eps_t            " << Fmt("%.4f", r.eps_t()) << "   (topological irregularity, "
      << r.inner_nodes() << " inner nodes)\n";
  out << "  eps_g            " << Fmt("%.4f", r.eps_g()) << "   (geometric irregularity)\n";
  out << "  scaled Jacobian  min " << Fmt("%.4f", sj.min()) << "  mean " << Fmt("%.4f", sj.mean())
      << "  < 0: " << sj.below_0() << "  < 0.2: " << sj.below_0_2() << "  < 0.5: " << sj.below_0_5() << "\n";
  if (r.has_improve() && (r.improve().hexes_below_target_before() > 0 || r.improve().polished())) {
    const v1::ImproveStats& im = r.improve();
    out << "  improved         min " << Fmt("%.4f", im.min_sj_before()) << " as built; "
        << im.hexes_below_target_before() << " -> " << im.hexes_below_target_after() << " hexes below "
        << Fmt("%.2f", im.target_min_sj()) << " (" << im.nodes_moved() << " nodes moved)\n";
    if (im.polished())
      out << "  polished         min " << Fmt("%.4f", im.min_sj_before_polish()) << " -> "
          << Fmt("%.4f", im.min_sj_after()) << " (towards " << Fmt("%.2f", im.polish_target()) << "; "
          << im.hexes_below_polish_target_after() << " hexes still below it)\n";
  }
  if (r.has_fit() && r.fit().solids() > 0) {
    const v1::FitStats& f = r.fit();
    out << "fitting\n";
    out << "  solids           " << f.solids() << "   (curved or slanted bodies; " << f.interface_nodes()
        << " interface nodes, " << f.feature_nodes() << " on sharp features)\n";
    out << "  node distance    max " << Fmt("%.3g", 100.0 * f.max_distance_relative()) << "% of the local size ("
        << G(f.max_distance()) << ")\n";
    out << "  padding hexes    " << f.padding_hexes() << "\n";
    if (f.volumes_size() > 0) {
      std::size_t name_width = 4;
      for (const auto& v : f.volumes()) name_width = std::max(name_width, v.name().size());
      out << "  volume error     " << PadLeft("id", 4) << "  " << Pad("name", name_width) << "  "
          << PadLeft("exact", 14) << "  " << PadLeft("error", 9) << "\n";
      for (const auto& v : f.volumes()) {
        out << "                   " << PadLeft(std::to_string(v.material()), 4) << "  " << Pad(v.name(), name_width)
            << "  " << PadLeft(v.exact_known() ? G(v.exact_volume()) : std::string("unknown"), 14) << "  "
            << PadLeft(v.exact_known() ? Fmt("%+.3f%%", 100.0 * v.relative_error()) : std::string("-"), 9) << "\n";
      }
    }
  }

  if (r.materials_size() > 0) {
    std::size_t name_width = 4;
    for (const auto& m : r.materials()) name_width = std::max(name_width, m.name().size());
    out << "materials\n";
    out << "  " << PadLeft("id", 4) << "  " << Pad("name", name_width) << "  " << PadLeft("hexes", 10) << "  "
        << PadLeft("volume", 14) << "\n";
    for (const auto& m : r.materials()) {
      out << "  " << PadLeft(std::to_string(m.material()), 4) << "  " << Pad(m.name(), name_width) << "  "
          << PadLeft(std::to_string(m.hexes()), 10) << "  " << PadLeft(G(m.volume()), 14) << "\n";
    }
  }
  if (r.stage_seconds_size() > 0) {
    double total = 0.0;
    out << "stages (s)\n";
    for (const auto& s : r.stage_seconds()) {
      out << "  " << Pad(s.stage(), 16) << " " << Fmt("%8.3f", s.seconds()) << "\n";
      total += s.seconds();
    }
    out << "  " << Pad("total", 16) << " " << Fmt("%8.3f", total) << "\n";
    // Locally the files are written while the quality is measured, so the wall time is less.
    if (wall_seconds > 0.0) out << "  " << Pad("wall", 16) << " " << Fmt("%8.3f", wall_seconds) << "\n";
  }
  if (r.warnings_size() > 0 || r.lost_volume_size() > 0) {
    out << "warnings\n";
    for (const auto& w : r.warnings()) out << "  " << w << "\n";
    // The core words lost volume as warnings; list the figures only when it did not.
    if (r.warnings_size() == 0) {
      for (const auto& l : r.lost_volume()) PrintLost(out, l.body(), l.exact_volume(), l.drm_volume());
    }
  }
  if (!written.empty()) {
    out << "written\n";
    for (const auto& path : written) out << "  " << path << "\n";
  }
}

void PrintDrmSummary(std::ostream& out, const std::string& name, const Recognition& recognition,
                     const std::string& written, bool figures_known) {
  static constexpr const char* kAxisNames[3] = {"x", "y", "z"};
  const DividedModel& drm = recognition.drm;
  out << "divided model: " << (name.empty() ? std::string("(unnamed)") : name) << "\n";
  std::size_t blocks = 1;
  long long cells = 1;
  for (int a = 0; a < 3; ++a) {
    const AxisPlanes& axis = drm.axes[static_cast<std::size_t>(a)];
    long long divisions = 0;
    for (int d : axis.divisions) divisions += d;
    blocks *= drm.blocks(a);
    cells *= divisions;
    out << "  " << kAxisNames[a] << ": " << axis.planes.size() << " planes, " << drm.blocks(a) << " blocks, "
        << divisions << " base cells\n";
    out << "     planes   ";
    for (double p : axis.planes) out << " " << G(p);
    out << "\n     divisions";
    for (int d : axis.divisions) out << " " << d;
    out << "\n";
  }
  out << "  blocks           " << blocks << "\n";
  out << "  base cells       " << cells << "\n";
  if (figures_known) {
    out << "  merged planes    " << recognition.merged_planes << "\n";
  } else {
    out << "  merged planes    (not reported by the server; `hexmesh mesh` lists lost volume)\n";
  }
  if (!recognition.lost.empty()) {
    out << "warnings\n";
    for (const LostVolume& l : recognition.lost) PrintLost(out, l.body, l.exact_volume, l.drm_volume);
  }
  if (!written.empty()) out << "written\n  " << written << "\n";
}

}  // namespace hexmesh::cli
