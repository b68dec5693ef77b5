#include "server/service/grpc_server.h"

#include <cmath>
#include <optional>
#include <vector>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/support/server_interceptor.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/core/util/bounded_file.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

constexpr size_t kMaxPemBytes = 1 << 20;

int Millis(double seconds) { return static_cast<int>(std::lround(seconds * 1000.0)); }

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(const GrpcServerOptions& options) {
  if (!options.tls()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions ssl;
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  MARRT_ASSIGN_OR_RETURN(pair.cert_chain, ReadPemFile(options.tls_cert_file, "--tls-cert"));
  MARRT_ASSIGN_OR_RETURN(pair.private_key, ReadPemFile(options.tls_key_file, "--tls-key"));
  ssl.pem_key_cert_pairs.push_back(std::move(pair));
  if (!options.tls_client_ca_file.empty()) {
    MARRT_ASSIGN_OR_RETURN(ssl.pem_root_certs, ReadPemFile(options.tls_client_ca_file, "--tls-client-ca"));
    ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(ssl);
}

// Server reflection is an rpc too: with tokens, a reflection call without a valid one is
// cancelled (an interceptor cannot answer with a status of its own). marrt.v1 calls are checked by
// the service itself (UNAUTHENTICATED, MarrtService::Identify); health stays open for probes.
class ReflectionAuthInterceptor final : public grpc::experimental::Interceptor {
 public:
  ReflectionAuthInterceptor(grpc::experimental::ServerRpcInfo* info, const TokenTable* tokens)
      : info_(info), tokens_(tokens) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(grpc::experimental::InterceptionHookPoints::POST_RECV_INITIAL_METADATA)) {
      std::optional<absl::string_view> authorization;
      const auto* metadata = methods->GetRecvInitialMetadata();
      if (auto it = metadata->find("authorization"); it != metadata->end()) {
        authorization = absl::string_view(it->second.data(), it->second.size());
      }
      if (!tokens_->Authenticate(authorization).ok()) info_->server_context()->TryCancel();
    }
    methods->Proceed();
  }

 private:
  grpc::experimental::ServerRpcInfo* const info_;
  const TokenTable* const tokens_;
};

class ReflectionAuthFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit ReflectionAuthFactory(const TokenTable* tokens) : tokens_(tokens) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override {
    if (absl::StartsWith(info->method(), "/grpc.reflection.")) return new ReflectionAuthInterceptor(info, tokens_);
    return nullptr;
  }

 private:
  const TokenTable* const tokens_;
};

}  // namespace

absl::Status GrpcServerOptions::Check() const {
  if (listen.empty()) return absl::InvalidArgumentError("--listen is empty");
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
  }
  if (!tls_client_ca_file.empty() && !tls()) {
    return absl::InvalidArgumentError("--tls-client-ca needs --tls-cert and --tls-key (mutual TLS is TLS)");
  }
  if (max_message_mb < 1 || max_message_mb > 1024)
    return absl::InvalidArgumentError("--max-message-mb must lie in [1, 1024]");
  if (!(keepalive_time_s >= 1.0 && keepalive_time_s <= 86400.0)) {
    return absl::InvalidArgumentError("--keepalive-time-s must lie in [1, 86400]");
  }
  if (!(keepalive_timeout_s >= 1.0 && keepalive_timeout_s <= 3600.0)) {
    return absl::InvalidArgumentError("--keepalive-timeout-s must lie in [1, 3600]");
  }
  if (!(min_client_ping_interval_s >= 1.0 && min_client_ping_interval_s <= 86400.0)) {
    return absl::InvalidArgumentError("the minimum client ping interval must lie in [1, 86400] s");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadPemFile(const std::string& path, const std::string& flag) {
  MARRT_ASSIGN_OR_RETURN(std::string text, ReadBoundedFile(path, kMaxPemBytes, flag));
  if (text.find("-----BEGIN ") == std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": '", path, "' holds no PEM block"));
  }
  return text;
}

absl::StatusOr<RunningServer> StartGrpcServer(const GrpcServerOptions& options, MarrtService* service) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  MARRT_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials, Credentials(options));
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  RunningServer running;
  builder.AddListeningPort(options.listen, credentials, &running.port);
  builder.SetMaxReceiveMessageSize(options.max_message_mb << 20);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, Millis(options.keepalive_time_s));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, Millis(options.keepalive_timeout_s));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS,
                             Millis(options.min_client_ping_interval_s));
  builder.RegisterService(service);
  if (const TokenTable* tokens = service->tokens()) {
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
    interceptors.push_back(std::make_unique<ReflectionAuthFactory>(tokens));
    builder.experimental().SetInterceptorCreators(std::move(interceptors));
  }
  running.server = builder.BuildAndStart();
  if (!running.server || running.port == 0) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ", options.listen,
                                               options.tls() ? " (with TLS: check the certificate and key)" : ""));
  }
  const std::string host = options.listen.substr(0, options.listen.rfind(':'));
  running.address = absl::StrCat(host, ":", running.port);
  SetServing(running.server.get(), true);
  if (grpc::HealthCheckServiceInterface* health = running.server->GetHealthCheckService()) {
    health->SetServingStatus(kLivenessService, true);
  }
  return running;
}

void SetServing(grpc::Server* server, bool serving) {
  grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
  if (health == nullptr) return;
  health->SetServingStatus("", serving);  // not the overload without a name: that sets liveness too
  health->SetServingStatus(v1::MarrtService::service_full_name(), serving);
}

}  // namespace marrt
