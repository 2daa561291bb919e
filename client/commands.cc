#include "client/commands.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>

#include "client/exit_codes.h"
#include "client/files.h"
#include "client/remote.h"
#include "client/watcher.h"
#include "client/report.h"
#include "convert/json.h"
#include "convert/model_from_proto.h"
#include "convert/quality_to_proto.h"
#include "core/pipeline.h"
#include "core/quality.h"
#include "io/mesh_writers.h"
#include "stream/status_name.h"

namespace hexmesh::cli {
namespace {

void PrintError(const std::string& message) { std::cerr << "hexmesh: error: " << message << std::endl; }

int Fail(int code, const std::string& message) {
  PrintError(message);
  return code;
}

int FailWith(const Error& error, const std::string& context) {
  if (error.code == ErrorCode::kCancelled) {
    std::cerr << "hexmesh: interrupted" << std::endl;
    return kExitInterrupted;
  }
  std::string message = context.empty() ? error.message : context + ": " + error.message;
  if (error.code == ErrorCode::kInternal) message += " (internal error: please report it)";
  return Fail(ExitCodeFor(error.code), message);
}

std::string JsonString(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// Progress on stderr: one rewritten line (a terminal), or one JSON object per line
// (--progress json); at most 10 updates a second within a stage.
class ProgressLine {
 public:
  explicit ProgressLine(bool enabled, bool json = false) : enabled_(enabled || json), json_(json) {}
  ~ProgressLine() { Clear(); }

  void Update(std::string_view stage, double fraction, std::string_view message, std::uint64_t hexes_so_far = 0) {
    if (!enabled_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    const bool new_stage = stage != stage_;
    if (!new_stage && fraction < 1.0 && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    stage_ = std::string(stage);
    std::string line;
    if (json_) {
      char number[32];
      std::snprintf(number, sizeof number, "%.4f", fraction);
      line = "{\"event\":\"progress\",\"stage\":" + JsonString(stage) + ",\"fraction\":" + number +
             ",\"message\":" + JsonString(message) + ",\"hexes_so_far\":" + std::to_string(hexes_so_far) + "}\n";
    } else {
      line = "\r\033[K" + stage_ + " " + std::to_string(static_cast<int>(fraction * 100.0 + 0.5)) + "%";
      if (!message.empty()) line += " " + std::string(message);
      if (hexes_so_far > 0) line += " (" + std::to_string(hexes_so_far) + " hexes)";
      shown_ = true;
    }
    std::fputs(line.c_str(), stderr);
    std::fflush(stderr);
  }

  void Clear() {
    if (!enabled_ || json_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    if (shown_) {
      std::fputs("\r\033[K", stderr);
      std::fflush(stderr);
      shown_ = false;
    }
  }

 private:
  bool enabled_;
  bool json_;
  std::mutex mutex_;
  std::string stage_;
  std::chrono::steady_clock::time_point last_{};
  bool shown_ = false;
};

RunContext MakeContext(const CommonOptions& common, ProgressLine* progress) {
  RunContext ctx;
  ctx.cancel = common.cancel;
  ctx.progress = [progress](std::string_view stage, double fraction, std::string_view message) {
    progress->Update(stage, fraction, message);
  };
  if (!common.quiet && common.verbose > 0) {
    const int verbose = common.verbose;
    ctx.log = [verbose, progress](LogLevel level, std::string_view message) {
      if (level == LogLevel::kDebug && verbose < 2) return;
      progress->Clear();
      const char* tag = level == LogLevel::kWarning ? "warning" : level == LogLevel::kInfo ? "info" : "debug";
      std::cerr << "hexmesh: " << tag << ": " << message << std::endl;
    };
  }
  return ctx;
}

bool Interrupted(const CommonOptions& common) {
  return common.cancel != nullptr && common.cancel->load(std::memory_order_relaxed);
}

bool ProgressWanted(const CommonOptions& common) {
  return common.progress == ProgressMode::kAuto && !common.quiet && ::isatty(STDERR_FILENO) == 1;
}
bool ProgressJson(const CommonOptions& common) { return common.progress == ProgressMode::kJson; }

RemoteOptions Remote(const CommonOptions& common) {
  RemoteOptions options;
  options.connection = common.connection;
  options.deadline_seconds = common.deadline_seconds;
  options.cancel = common.cancel;
  if (!common.quiet) {
    const std::string server = common.server;
    options.warn = [server](const std::string& message) {
      std::cerr << "hexmesh: warning: server " << server << ": " << message << std::endl;
    };
  }
  return options;
}

std::string Seconds(double s) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g s", s);
  return buffer;
}

// --deadline for a local run: a cancel flag raised by Ctrl-C (common.cancel) or when the
// deadline passes, for as long as it lives.
class LocalDeadline {
 public:
  explicit LocalDeadline(const CommonOptions& common) : common_(common) {
    if (common.deadline_seconds <= 0.0) return;
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(common.deadline_seconds));
    watcher_.emplace(std::chrono::milliseconds(10), [this, end] {
      if (Interrupted(common_)) flag_.store(true);
      if (std::chrono::steady_clock::now() < end) return false;
      expired_.store(true);
      flag_.store(true);
      return true;
    });
  }
  const std::atomic<bool>* flag() const { return watcher_ ? &flag_ : common_.cancel; }
  bool expired() const { return expired_.load(); }

 private:
  const CommonOptions& common_;
  std::atomic<bool> flag_{false};
  std::atomic<bool> expired_{false};
  std::optional<Watcher> watcher_;  // last: stopped before the flags go
};

// What to look at when a call could not get through or was refused.
std::string Hint(grpc::StatusCode code, const Connection& connection) {
  if (code == grpc::StatusCode::UNAVAILABLE) {
    return connection.tls ? " (no server there, draining, or the TLS handshake failed: check --tls-ca, and "
                            "--tls-cert/--tls-key if the server wants a client certificate)"
                          : " (no server there, draining, or a TLS server: then pass --tls-ca FILE)";
  }
  if (code == grpc::StatusCode::UNAUTHENTICATED) {
    return connection.token.empty() ? " (pass --auth-token-file FILE or set $HEXMESH_TOKEN)"
                                    : " (the server refused the token of --auth-token-file / $HEXMESH_TOKEN)";
  }
  return "";
}

// A failed server call: 130 when Ctrl-C cancelled it, else 64 + its status code.
int FailCall(const grpc::Status& status, const CommonOptions& common, const std::string& context) {
  if (Interrupted(common) && status.error_code() == grpc::StatusCode::CANCELLED) {
    std::cerr << "hexmesh: interrupted" << std::endl;
    return kExitInterrupted;
  }
  std::string message = "server " + common.server + ": " + stream::StatusCodeName(status.error_code());
  if (!status.error_message().empty()) {
    message += ": ";
    if (!context.empty() && status.error_code() == grpc::StatusCode::INVALID_ARGUMENT) message += context + ": ";
    message += status.error_message();
  }
  message += Hint(status.error_code(), common.connection);
  return Fail(kExitCallBase + static_cast<int>(status.error_code()), message);
}


// Every body given as file.path without data: the file is read (relative to the model
// file's directory, absolute paths as they are) into data, so that a local run and a server
// get the same bytes; `path` stays, as the name the messages use. A file shared by several
// bodies (DXF layers) is read once.
Status ReadGeometryFiles(v1::MeshRequest& request, const std::string& model_path) {
  std::map<std::string, std::string> read;
  for (int i = 0; i < request.bodies_size(); ++i) {
    v1::Body& body = *request.mutable_bodies(i);
    if (!body.has_file() || !body.file().data().empty() || body.file().path().empty()) continue;
    const std::string& given = body.file().path();
    const std::string label =
        "bodies[" + std::to_string(i) + "]" + (body.name().empty() ? "" : " (" + body.name() + ")");
    const std::string resolved = ResolveBeside(model_path, given);
    auto it = read.find(resolved);
    if (it == read.end()) {
      auto bytes = ReadWholeFile(resolved);
      if (!bytes) return InvalidArgument(label + ": file.path \"" + given + "\": " + bytes.error().message);
      it = read.emplace(resolved, std::move(*bytes)).first;
    }
    if (it->second.empty())
      return InvalidArgument(label + ": file.path \"" + given + "\": the file '" + resolved +
                             "' is empty (0 bytes)");
    body.mutable_file()->set_data(it->second);
  }
  return {};
}

// Reads and converts the model file; on failure prints the error and sets `exit_code`.
struct LoadedModel {
  v1::MeshRequest request;
  Model model;
  std::vector<std::string> warnings;  // of the CAD readers (ModelFromProto)
};

std::optional<LoadedModel> LoadModel(const std::string& path, int* exit_code) {
  auto text = ReadWholeFile(path);
  if (!text) {
    *exit_code = FailWith(text.error(), "");
    return std::nullopt;
  }
  auto request = convert::ParseMeshRequestJson(*text);
  if (!request) {
    *exit_code = FailWith(request.error(), path);
    return std::nullopt;
  }
  if (Status s = ReadGeometryFiles(*request, path); !s) {
    *exit_code = FailWith(s.error(), path);
    return std::nullopt;
  }
  std::vector<std::string> warnings;
  auto model = convert::ModelFromProto(*request, &warnings);
  if (!model) {
    *exit_code = FailWith(model.error(), path);
    return std::nullopt;
  }
  return LoadedModel{std::move(*request), std::move(*model), std::move(warnings)};
}

// The readers' warnings, for the commands without a quality report.
void PrintWarnings(const std::vector<std::string>& warnings, const CommonOptions& common) {
  if (common.quiet) return;
  for (const std::string& w : warnings) std::cerr << "hexmesh: warning: " << w << std::endl;
}

// `hexmesh mesh` lists the readers' warnings in its report; a run that ends before the report
// (an error) prints them on stderr instead, as they may explain it.
class WarningsUnlessReported {
 public:
  WarningsUnlessReported(const std::vector<std::string>& warnings, const CommonOptions& common)
      : warnings_(warnings), common_(common) {}
  ~WarningsUnlessReported() {
    if (!reported_) PrintWarnings(warnings_, common_);
  }
  WarningsUnlessReported(const WarningsUnlessReported&) = delete;
  WarningsUnlessReported& operator=(const WarningsUnlessReported&) = delete;
  void Reported() { reported_ = true; }

 private:
  const std::vector<std::string>& warnings_;
  const CommonOptions& common_;
  bool reported_ = false;
};

// Output paths: a failed check of one of them (before any work) exits 74.
int CheckOutputs(const std::vector<std::string>& paths) {
  for (const std::string& path : paths) {
    if (Status s = CheckWritable(path); !s) return Fail(kExitIoErr, s.error().message);
  }
  return kExitOk;
}

}  // namespace

int RunMesh(const MeshCommand& command, const CommonOptions& common) {
  // 1. Everything about the command line and the outputs is checked before meshing.
  if (!common.server.empty() && command.attempt_threads != 0)
    return Fail(kExitUsage, "--attempt-threads applies to local runs: a server sets its own (hexmesh-server --attempt-threads)");
  std::vector<std::string> to_check;
  std::set<std::string> seen;
  for (const std::string& path : command.outputs) {
    if (!io::IsSupportedMeshPath(path)) {
      const std::string ext = Extension(path);
      return Fail(kExitUsage, "-o " + path + ": unknown mesh format '" + (ext.empty() ? "(no extension)" : ext) +
                                  "' (use .msh, .vtu or .inp)");
    }
    if (!seen.insert(path).second) return Fail(kExitUsage, "-o " + path + ": given twice");
    to_check.push_back(path);
  }
  if (!command.stats_json.empty()) {
    if (seen.count(command.stats_json) != 0) {
      return Fail(kExitUsage, "--stats-json " + command.stats_json + ": also given as -o");
    }
    to_check.push_back(command.stats_json);
  }
  if (int code = CheckOutputs(to_check); code != kExitOk) return code;

  // 2. The model and the optional DRM edits.
  int exit_code = kExitOk;
  auto loaded = LoadModel(command.model_path, &exit_code);
  if (!loaded) return exit_code;
  WarningsUnlessReported input_warnings(loaded->warnings, common);

  GenerateOptions options;
  if (command.attempt_threads != 0) options.attempt_threads = command.attempt_threads;
  auto improve = convert::ImproveOptionsFromProto(loaded->request, options.improve);
  if (!improve) return FailWith(improve.error(), command.model_path);
  options.improve = *improve;
  if (!command.drm_path.empty()) {
    auto text = ReadWholeFile(command.drm_path);
    if (!text) return FailWith(text.error(), "");
    auto drm_message = convert::ParseDividedModelJson(*text);
    if (!drm_message) return FailWith(drm_message.error(), command.drm_path);
    auto drm = convert::DrmFromProto(*drm_message, "drm");
    if (!drm) return FailWith(drm.error(), command.drm_path);
    options.drm_edits = std::move(*drm);
    *loaded->request.mutable_drm() = std::move(*drm_message);  // what a server gets
  } else if (loaded->request.has_drm()) {
    auto drm = convert::DrmFromProto(loaded->request.drm(), "drm");
    if (!drm) return FailWith(drm.error(), command.model_path);
    options.drm_edits = std::move(*drm);
  }
  const std::string input_context =
      command.drm_path.empty() ? command.model_path : command.model_path + " / " + command.drm_path;
  const bool remote = !common.server.empty();
  if (remote) {
    // The input files are checked here, as the local run checks them, so that an invalid
    // file is exit 65 whichever backend meshes it (recognition is cheap; meshing is not).
    if (Status s = ValidateModel(loaded->model); !s) return FailWith(s.error(), command.model_path);
    if (options.drm_edits) {
      auto recognized = RecognizeShapes(loaded->model, RecognizeOptions{}, RunContext{});
      if (!recognized) return FailWith(recognized.error(), command.model_path);
      auto edited = ApplyDrmEdits(loaded->model, *recognized, *options.drm_edits);
      if (!edited) return FailWith(edited.error(), input_context);
    }
  }

  // The outputs: each file is written to a temporary and renamed, so none is half-written.
  // Returns 0 or the exit code. Locally it runs while the core measures the quality.
  ProgressLine progress(ProgressWanted(common), ProgressJson(common));
  std::vector<std::string> written;
  double write_seconds = 0.0;
  auto write_outputs = [&](const HexMesh& mesh) -> int {
    const auto write_start = std::chrono::steady_clock::now();
    // Only the .vtu carries the per-hex scaled Jacobian; skip the pass otherwise.
    const bool any_vtu = std::any_of(command.outputs.begin(), command.outputs.end(), [](const std::string& p) {
      return p.size() >= 4 && p.compare(p.size() - 4, 4, ".vtu") == 0;
    });
    const std::vector<double> scaled_jacobian = any_vtu ? ScaledJacobians(mesh) : std::vector<double>{};
    io::WriteOptions write_options;
    write_options.msh = command.binary ? io::MshEncoding::kBinary : io::MshEncoding::kAscii;
    for (const std::string& path : command.outputs) {
      if (Interrupted(common)) {
        std::cerr << "hexmesh: interrupted" << std::endl;
        return kExitInterrupted;
      }
      progress.Update("write", 0.0, path);
      Status s = io::WriteMeshFile(path, mesh, scaled_jacobian, write_options);
      progress.Clear();
      if (!s) {
        const bool io_failure = s.error().message.rfind("cannot write", 0) == 0;
        return io_failure ? Fail(kExitIoErr, s.error().message) : FailWith(s.error(), path);
      }
      written.push_back(path);
    }
    write_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
    return 0;
  };

  // 3. Mesh, here or on the server; either way a HexMesh and its quality report.
  const auto mesh_start = std::chrono::steady_clock::now();
  std::optional<MeshResult> local_result;
  RemoteMesh remote_result;
  v1::QualityReport report;
  if (!remote) {
    LocalDeadline deadline(common);
    RunContext ctx = MakeContext(common, &progress);
    ctx.cancel = deadline.flag();
    int write_exit = 0;
    if (!command.outputs.empty()) {
      options.on_mesh_built = [&](const HexMesh& mesh) -> Status {
        write_exit = write_outputs(mesh);
        if (write_exit != 0) return Error{ErrorCode::kInternal, "the mesh files were not written"};
        return {};
      };
    }
    auto result = GenerateMesh(loaded->model, options, ctx);
    progress.Clear();
    if (write_exit != 0) return write_exit;  // its message is printed already
    if (!result && deadline.expired()) {
      return Fail(kExitCallBase + static_cast<int>(grpc::StatusCode::DEADLINE_EXCEEDED),
                  "DEADLINE_EXCEEDED: meshing took longer than --deadline " + Seconds(common.deadline_seconds));
    }
    if (!result) {
      const std::string context = result.error().code == ErrorCode::kInvalidArgument ? input_context : std::string();
      return FailWith(result.error(), context);
    }
    local_result = std::move(*result);
    report = convert::QualityToProto(*local_result, loaded->model.name, loaded->warnings);
  } else {
    grpc::Status status = RemoteGenerate(
        loaded->request, Remote(common),
        [&progress](const v1::Progress& p) { progress.Update(p.stage(), p.fraction(), p.message(), p.hexes_so_far()); },
        &remote_result);
    progress.Clear();
    if (!status.ok()) return FailCall(status, common, input_context);
    report = std::move(remote_result.quality);
    if (!command.outputs.empty()) {
      if (int code = write_outputs(remote_result.mesh); code != 0) return code;
    }
  }

  // 4. The report: the write stage (locally it overlapped "quality").
  if (!command.outputs.empty()) {
    v1::StageSeconds* write = report.add_stage_seconds();
    write->set_stage("write");
    write->set_seconds(write_seconds);
  }
  if (!command.stats_json.empty()) {
    Status s = WriteFileAtomic(command.stats_json, convert::ToJson(report, convert::JsonNames::kProtoNames));
    if (!s) return Fail(kExitIoErr, s.error().message);
    written.push_back(command.stats_json);
  }

  input_warnings.Reported();  // in the report's warnings (locally QualityToProto, remotely the server)
  PrintQualityTable(std::cout, report, written,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - mesh_start).count());
  std::cout.flush();
  return Interrupted(common) ? kExitInterrupted : kExitOk;
}

int RunRecognize(const RecognizeCommand& command, const CommonOptions& common) {
  if (int code = CheckOutputs({command.output}); code != kExitOk) return code;

  int exit_code = kExitOk;
  auto loaded = LoadModel(command.model_path, &exit_code);
  if (!loaded) return exit_code;

  PrintWarnings(loaded->warnings, common);
  if (Status s = ValidateModel(loaded->model); !s) return FailWith(s.error(), command.model_path);

  if (!common.server.empty()) {
    v1::DividedModel drm;
    grpc::Status status = RemoteRecognize(loaded->request, Remote(common), &drm);
    if (!status.ok()) return FailCall(status, common, command.model_path);
    auto checked = convert::DrmFromProto(drm, "drm");
    if (!checked) return Fail(kExitInternal, "server " + common.server + ": invalid divided model: " + checked.error().message);
    Status s = WriteFileAtomic(command.output, convert::ToJson(drm));
    if (!s) return Fail(kExitIoErr, s.error().message);
    Recognition recognition;
    recognition.drm = std::move(*checked);
    PrintDrmSummary(std::cout, loaded->model.name, recognition, command.output, /*figures_known=*/false);
    std::cout.flush();
    return Interrupted(common) ? kExitInterrupted : kExitOk;
  }

  ProgressLine progress(ProgressWanted(common), ProgressJson(common));
  const RunContext ctx = MakeContext(common, &progress);
  auto recognition = RecognizeShapes(loaded->model, RecognizeOptions{}, ctx);
  progress.Clear();
  if (!recognition) {
    return FailWith(recognition.error(),
                    recognition.error().code == ErrorCode::kInvalidArgument ? command.model_path : std::string());
  }

  Status s = WriteFileAtomic(command.output, convert::ToJson(convert::DrmToProto(recognition->drm)));
  if (!s) return Fail(kExitIoErr, s.error().message);

  PrintDrmSummary(std::cout, loaded->model.name, *recognition, command.output);
  std::cout.flush();
  return Interrupted(common) ? kExitInterrupted : kExitOk;
}

int RunHealth(const HealthCommand& command, const CommonOptions& common) {
  int serving = 0;
  grpc::Status status = RemoteHealth(Remote(common), command.service, &serving);
  if (!status.ok()) return FailCall(status, common, "");
  static constexpr const char* kNames[] = {"UNKNOWN", "SERVING", "NOT_SERVING", "SERVICE_UNKNOWN"};
  const char* name = serving >= 0 && serving <= 3 ? kNames[serving] : "UNKNOWN";
  std::cout << common.server << (command.service.empty() ? "" : " " + command.service) << ": " << name << std::endl;
  return serving == 1 ? kExitOk : kExitNotServing;
}

}  // namespace hexmesh::cli
