#include "server/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "emotion/mutex.h"
#include "emotion/v1/channel.h"
#include "emotion/v1/listen_address.h"
#include "emotion/v1/mutex_checks.h"
#include "emotion/v1/stream_limits.h"
#include "ops/log.h"
#include "ops/metrics.h"
#include "server/rpc/services.h"
#include "server/store/lease_store.h"
#include "server/store/store.h"

namespace emotion::server {

namespace {

// A PEM file the options name (v1::ReadPemFile: at most 1 MiB), its error as the API's.
ApiResult<std::string> ReadFile(const std::string& path, const char* what) {
  Result<std::string> pem = v1::ReadPemFile(path, what);
  if (!pem.ok()) return ApiStatus::InvalidArgument(pem.status().message());
  return std::move(*pem);
}

// --advertise: HOST:PORT (0: the port --listen gets), as clients take it (v1::ReplicaAddressPort).
ApiResult<int> AdvertisedPort(const std::string& advertise) {
  const int port = v1::ReplicaAddressPort(advertise);
  if (port < 0) {
    return ApiStatus::InvalidArgument(
        "--advertise must be HOST:PORT (a name or an IP address, at most 255 bytes), not '" +
        advertise + "'");
  }
  return port;
}

}  // namespace

ApiStatus CheckListenAddress(const ServerOptions& options) {
  const auto colon = options.listen.rfind(':');
  if (colon == std::string::npos || colon + 1 == options.listen.size()) {
    return ApiStatus::InvalidArgument("--listen must be HOST:PORT, not '" + options.listen + "'");
  }
  if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
    return ApiStatus::InvalidArgument("--tls-cert and --tls-key go together");
  }
  if (options.tls_cert_file.empty() && !options.allow_remote &&
      !v1::ListensOnLoopbackOnly(options.listen)) {
    return ApiStatus::InvalidArgument(
        "refusing to listen on " + options.listen +
        " without TLS: tokens and passwords would cross the network in clear text; give "
        "--tls-cert/--tls-key, or --allow-remote on a network you trust");
  }
  return ApiStatus::Ok();
}

struct Server::Impl {
  // A start that failed half way: the hub stops before the writer it uses, and the writer (whose
  // thread calls the hub) before the hub goes.
  ~Impl() {
    if (hub) hub->Shutdown();
    if (writer) writer->Stop();
  }
  ServerOptions options;
  // First: the hub, the writer and the services count into it until they are gone.
  std::unique_ptr<ServerMetrics> metrics = std::make_unique<ServerMetrics>();
  std::unique_ptr<Store> store;
  std::unique_ptr<RoutineCache> routine_cache;  // before the hub and the services that use it
  std::unique_ptr<SessionHub> hub;
  std::unique_ptr<IngestWriter> writer;
  // Before the services and the gRPC server: their streams' reactors remove themselves from it.
  std::unique_ptr<StreamGuard> guard;
  std::unique_ptr<Peers> peers;  // before the services that use it
  std::unique_ptr<AccountsService> accounts;
  std::unique_ptr<RoutinesService> routines;
  std::unique_ptr<SessionsService> sessions;
  std::unique_ptr<HistoryService> history;
  std::unique_ptr<ProgrammesService> programmes;
  std::unique_ptr<grpc::Server> grpc_server;
  // Last: stops serving, and so reading the hub and the writer, before they go.
  std::unique_ptr<ops::Listener> metrics_listener;
  Mutex mu;
  CondVar stopped_cv;
  bool stopping ABSL_GUARDED_BY(mu) = false;
  bool stopped ABSL_GUARDED_BY(mu) = false;
};

namespace {

// What is live is read at each scrape (SessionHub::Census, the writer's queue), on the listener's
// thread; the counters move where things happen.
ApiStatus ServeMetrics(Server::Impl& impl) {
  if (impl.options.metrics_listen.empty()) return ApiStatus::Ok();
  auto address = ops::ListenAddress(impl.options.metrics_listen);
  if (!address.ok()) return address.status();
  SessionHub* hub = impl.hub.get();
  IngestWriter* writer = impl.writer.get();
  ServerMetrics* metrics = impl.metrics.get();
  auto listener = ops::Listener::Start(*address, metrics->registry(), [hub, writer, metrics] {
    ServerMetrics::Now now = hub->Census();
    now.writer_queue_frames = writer->unstored();
    metrics->Set(now);
  });
  if (!listener.ok()) return listener.status();
  impl.metrics_listener = std::move(*listener);
  return ApiStatus::Ok();
}

}  // namespace

ApiResult<std::unique_ptr<Server>> Server::Start(const ServerOptions& options) {
  if (ApiStatus s = CheckListenAddress(options); !s.ok()) return s;
  int advertised_port = 0;
  std::string advertise = options.advertise;
  if (!advertise.empty()) {
    auto port = AdvertisedPort(advertise);
    if (!port.ok()) return port.status();
    advertised_port = *port;
    const int listen_port = v1::ReplicaAddressPort(options.listen);
    if (advertised_port == 0 && listen_port > 0) {
      // The port is known before it is bound: leases from the first stream on.
      advertise = advertise.substr(0, advertise.rfind(':') + 1) + std::to_string(listen_port);
      advertised_port = listen_port;
    }
  }
  v1::DisableMutexDeadlockDetection();
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  Store::Options store_options;
  store_options.path = options.db_path;
  store_options.database = options.database;
  store_options.accounts = options.accounts;
  store_options.clock = options.clock;
  auto store = Store::Open(store_options);
  if (!store.ok()) return store.status();
  impl->store = std::move(*store);
  impl->routine_cache = std::make_unique<RoutineCache>(*impl->store);
  impl->hub = std::make_unique<SessionHub>(*impl->store, *impl->routine_cache, options.hub,
                                           impl->metrics.get());
  IngestWriter::Options writer_options;
  writer_options.path = options.db_path;
  writer_options.database = options.database;
  writer_options.min_interval = options.commit_interval;
  writer_options.max_unstored_frames = options.max_unstored_frames;
  writer_options.metrics = impl->metrics.get();
  SessionHub* hub = impl->hub.get();
  writer_options.on_lost_lease = [hub](std::int64_t id) { hub->OnLostLease(id); };
  auto writer = IngestWriter::Start(
      writer_options, [hub](std::int64_t id, std::uint64_t seq) { hub->OnDurable(id, seq); });
  if (!writer.ok()) return writer.status();
  impl->writer = std::move(*writer);
  impl->hub->Start(impl->writer.get());
  // With an address to advertise, this server is one of several replicas: sessions run under
  // leases (docs/server.md, "Replicas"), from the first stream on. For port 0 the name waits
  // for the port, which no client can know before Start returns.
  const std::string instance = NewToken().substr(0, 12);
  if (!advertise.empty() && advertised_port != 0) impl->hub->Lead(LeaseOwner(advertise, instance));

  const ServiceOptions& service_options = options.service;
  impl->accounts =
      std::make_unique<AccountsService>(*impl->store, service_options, impl->metrics.get());
  impl->routines =
      std::make_unique<RoutinesService>(*impl->store, *impl->routine_cache, service_options);
  impl->guard = std::make_unique<StreamGuard>(*impl->store, options.revocation_interval,
                                              options.max_streams_per_account);
  impl->guard->Start();
  std::string peer_ca;
  if (!options.peer_ca_file.empty()) {
    auto pem = ReadFile(options.peer_ca_file, "--peer-ca file");
    if (!pem.ok()) return pem.status();
    peer_ca = std::move(*pem);
  }
  // A token goes with a forwarded call: in plain text only from a server that takes it in plain
  // text itself.
  if (!peer_ca.empty() || options.tls_cert_file.empty()) {
    impl->peers = std::make_unique<Peers>(std::move(peer_ca));
  } else if (!advertise.empty()) {
    ops::Log(ops::Severity::kWarning, "peer_ca_missing",
             "TLS without --peer-ca: calibration requests are not forwarded to the replica that "
             "runs a session");
  }
  impl->sessions = std::make_unique<SessionsService>(*impl->store, *impl->hub, *impl->routine_cache,
                                                     *impl->guard, service_options, options.hub,
                                                     impl->peers.get(), impl->metrics.get());
  impl->history = std::make_unique<HistoryService>(*impl->store, *impl->guard, options.exports);
  impl->programmes = std::make_unique<ProgrammesService>(*impl->store);

  std::shared_ptr<grpc::ServerCredentials> credentials;
  if (!options.tls_cert_file.empty()) {
    auto cert = ReadFile(options.tls_cert_file, "TLS certificate");
    if (!cert.ok()) return cert.status();
    auto key = ReadFile(options.tls_key_file, "TLS key");
    if (!key.ok()) return key.status();
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back({*key, *cert});
    credentials = grpc::SslServerCredentials(ssl);
  } else {
    credentials = grpc::InsecureServerCredentials();
  }
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(options.listen, credentials, &port);
  builder.SetMaxReceiveMessageSize(static_cast<int>(options.max_message_bytes));
  builder.SetMaxSendMessageSize(64 << 20);
  const TransportOptions& t = options.transport;
  const auto ms = [](std::chrono::milliseconds d) { return static_cast<int>(d.count()); };
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, t.max_concurrent_streams);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, ms(t.keepalive_time));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, ms(t.keepalive_timeout));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 0);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS,
                             ms(t.min_ping_interval));
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, 2);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, ms(t.max_connection_age));
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS, ms(t.max_connection_age_grace));
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, ms(t.max_connection_idle));
  builder.RegisterService(impl->accounts.get());
  builder.RegisterService(impl->routines.get());
  builder.RegisterService(impl->sessions.get());
  builder.RegisterService(impl->history.get());
  builder.RegisterService(impl->programmes.get());
  impl->grpc_server = builder.BuildAndStart();
  if (!impl->grpc_server || port == 0) {
    return ApiStatus::Unavailable("cannot listen on " + options.listen);
  }
  if (!advertise.empty() && advertised_port == 0) {
    const std::string host = advertise.substr(0, advertise.rfind(':'));
    impl->hub->Lead(LeaseOwner(host + ":" + std::to_string(port), instance));
  }
  if (ApiStatus s = ServeMetrics(*impl); !s.ok()) return s;
  std::unique_ptr<Server> server(new Server(std::move(impl)));
  server->port_ = port;
  return server;
}

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

int Server::metrics_port() const {
  return impl_->metrics_listener ? impl_->metrics_listener->port() : 0;
}

Server::~Server() { Shutdown(); }

void Server::Shutdown() {
  {
    MutexLock lock(impl_->mu);
    if (impl_->stopping) return;
    impl_->stopping = true;
  }
  impl_->guard->Stop();
  impl_->sessions->Stop();
  impl_->hub->Shutdown();
  // Unary calls in flight get a moment to finish; streams were cut off above.
  impl_->grpc_server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  impl_->grpc_server->Wait();
  impl_->writer->Stop();
  // This server's active sessions are interrupted (resumable) and, with leases, free for the
  // next replica at once rather than when the leases expire.
  const std::string owner = impl_->hub->owner();
  ApiStatus left = impl_->store->leases().InterruptUnheld(owner, NowMs());
  if (left.ok() && !owner.empty()) left = impl_->store->leases().ReleaseAll(owner);
  if (!left.ok()) {
    ops::Log(ops::Severity::kError, "leases_not_released",
             "stopping: the sessions were not handed over: " + left.message());
  }
  MutexLock lock(impl_->mu);
  impl_->stopped = true;
  impl_->stopped_cv.NotifyAll();
}

std::size_t Server::live_sessions() const { return impl_->hub->live_count(); }

void Server::Wait() {
  MutexLock lock(impl_->mu);
  impl_->stopped_cv.Wait(lock,
                         [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(impl_->mu) { return impl_->stopped; });
}

ApiStatus CreateAdmin(const std::string& db_path, const std::string& name,
                      const std::string& password, const PasswordLimits& limits) {
  Store::Options options;
  options.path = db_path;
  options.accounts.password_limits = limits;
  auto store = Store::Open(options);
  if (!store.ok()) return store.status();
  auto account = (*store)->accounts().CreateAccount(name, password, Role::kAdmin, "");
  return account.status();
}

}  // namespace emotion::server
