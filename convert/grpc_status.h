// The one mapping from core errors to gRPC statuses (used by the service).
#pragma once

#include <grpcpp/support/status.h>

#include "core/result.h"

namespace hexmesh::convert {

// kInvalidArgument -> INVALID_ARGUMENT, kResourceExhausted -> RESOURCE_EXHAUSTED,
// kCancelled -> CANCELLED, kInternal -> INTERNAL; the message is kept.
grpc::StatusCode ToGrpcStatusCode(ErrorCode code);
grpc::Status ToGrpcStatus(const Error& error);

}  // namespace hexmesh::convert
