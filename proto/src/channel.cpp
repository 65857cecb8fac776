#include "emotion/v1/channel.h"

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>

#include <fstream>
#include <mutex>

#include "emotion/v1/mutex_checks.h"

namespace emotion::v1 {

Result<std::string> ReadPemFile(const std::string& path, const std::string& what) {
  constexpr std::size_t kMaxBytes = 1 << 20;
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status::NotFound("cannot open the " + what + " " + path);
  std::string pem(kMaxBytes + 1, '\0');
  f.read(pem.data(), static_cast<std::streamsize>(pem.size()));
  pem.resize(static_cast<std::size_t>(f.gcount()));
  if (pem.size() > kMaxBytes) {
    return Status::InvalidArgument("the " + what + " " + path + " is larger than 1 MiB");
  }
  return pem;
}

Result<std::string> ReadCaFile(const std::string& path) {
  Result<std::string> pem = ReadPemFile(path, "CA file");
  if (!pem.ok()) return pem.status();
  if (pem->find("-----BEGIN CERTIFICATE-----") == std::string::npos) {
    return Status::InvalidArgument("the CA file " + path + " holds no PEM certificate");
  }
  return pem;
}

std::shared_ptr<grpc::Channel> OpenChannel(const ChannelOptions& options) {
  static std::once_flag once;
  std::call_once(once, DisableMutexDeadlockDetection);
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(static_cast<int>(options.max_receive_bytes));
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, static_cast<int>(options.keepalive_time.count()));
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, static_cast<int>(options.keepalive_timeout.count()));
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 0);
  // A watcher's stream may carry nothing for minutes (the expert waits): keep pinging anyway.
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  // gRPC's own floor between pings on a quiet connection is 5 minutes; ours is keepalive_time.
  args.SetInt(GRPC_ARG_HTTP2_MIN_SENT_PING_INTERVAL_WITHOUT_DATA_MS,
              static_cast<int>(options.keepalive_time.count()));
  if (options.reconnect_backoff.count() > 0) {
    const int backoff = static_cast<int>(options.reconnect_backoff.count());
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, backoff);
    args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, backoff);
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, backoff);
  }
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (!options.ca_pem.empty()) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = options.ca_pem;
    credentials = grpc::SslCredentials(ssl);
  }
  return grpc::CreateCustomChannel(options.server, credentials, args);
}

}  // namespace emotion::v1
