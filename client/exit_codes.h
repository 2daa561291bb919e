// The CLI's exit codes (sysexits-style; documented in README.md and `hexmesh --help`).
#pragma once

#include "core/result.h"

namespace hexmesh::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 2;          // bad command line
inline constexpr int kExitDataErr = 65;       // input file unreadable or invalid (INVALID_ARGUMENT)
inline constexpr int kExitBudget = 72;        // element budget exceeded (64 + RESOURCE_EXHAUSTED 8)
inline constexpr int kExitIoErr = 74;         // an output file cannot be written
inline constexpr int kExitInternal = 77;      // a bug in hexmesh (INTERNAL)
inline constexpr int kExitInterrupted = 130;  // SIGINT / SIGTERM
inline constexpr int kExitCallBase = 64;      // a call to the server failed: 64 + its gRPC status code
inline constexpr int kExitNotServing = 78;    // `hexmesh health`: NOT_SERVING (64 + UNAVAILABLE 14)

constexpr int ExitCodeFor(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return kExitDataErr;
    case ErrorCode::kResourceExhausted: return kExitBudget;
    case ErrorCode::kCancelled: return kExitInterrupted;
    case ErrorCode::kInternal: return kExitInternal;
  }
  return kExitInternal;
}

inline constexpr const char* kExitCodesHelp =
    "Exit codes:\n"
    "  0    done\n"
    "  2    usage error (bad option, unknown output extension, --local with --server)\n"
    "  65   the input file is unreadable or invalid (bad JSON, a field the core rejects)\n"
    "  72   the element budget (density.maxElements) would be exceeded\n"
    "  74   an output file cannot be written\n"
    "  77   internal error (a bug in hexmesh)\n"
    "  130  interrupted (Ctrl-C cancels a server call too)\n"
    "  64+N a call to the server (--server, $HEXMESH_SERVER) failed with gRPC status N, e.g.\n"
    "       67 INVALID_ARGUMENT, 68 DEADLINE_EXCEEDED, 72 RESOURCE_EXHAUSTED, 77 INTERNAL,\n"
    "       78 UNAVAILABLE (server down or draining, or TLS mismatch; `hexmesh health`: NOT_SERVING),\n"
    "       80 UNAUTHENTICATED (no or a wrong --auth-token-file / $HEXMESH_TOKEN)\n";

}  // namespace hexmesh::cli
