#include "client/connection.h"

#include <chrono>
#include <cmath>

#include <grpcpp/support/client_interceptor.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "server/core/util/bounded_file.h"
#include "server/core/util/status_macros.h"

namespace marrt::client {
namespace {

// Adds `authorization: Bearer <token>` to every call of the channel (plaintext channels take no
// call credentials, so an interceptor does it for both kinds).
class BearerInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit BearerInterceptor(const std::string* header) : header_(header) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->emplace("authorization", *header_);
    }
    methods->Proceed();
  }

 private:
  const std::string* header_;
};

class BearerInterceptorFactory final : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerInterceptorFactory(std::string token) : header_("Bearer " + std::move(token)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(grpc::experimental::ClientRpcInfo*) override {
    return new BearerInterceptor(&header_);
  }

 private:
  const std::string header_;
};

absl::StatusOr<std::string> ReadToken(const std::string& path) {
  MARRT_ASSIGN_OR_RETURN(const std::string text, ReadBoundedFile(path, 64 << 10, "--token-file"));
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line.front() == '#') continue;
    if (line.find_first_of(" \t") != absl::string_view::npos) {
      return absl::InvalidArgumentError(absl::StrCat("--token-file: '", path, "': the token line holds white space"));
    }
    return std::string(line);
  }
  return absl::InvalidArgumentError(absl::StrCat("--token-file: '", path, "' holds no token"));
}

absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> Credentials(const ConnectionOptions& options) {
  if (!options.tls()) return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions ssl;
  MARRT_ASSIGN_OR_RETURN(ssl.pem_root_certs, ReadBoundedFile(options.tls_ca_file, 1 << 20, "--tls-ca"));
  if (!options.tls_cert_file.empty()) {
    MARRT_ASSIGN_OR_RETURN(ssl.pem_cert_chain, ReadBoundedFile(options.tls_cert_file, 1 << 20, "--tls-cert"));
    MARRT_ASSIGN_OR_RETURN(ssl.pem_private_key, ReadBoundedFile(options.tls_key_file, 1 << 20, "--tls-key"));
  }
  return grpc::SslCredentials(ssl);
}

}  // namespace

absl::Status ConnectionOptions::Check() const {
  if (address.empty()) return absl::InvalidArgumentError("--server is empty");
  if (!(connect_timeout_s > 0.0)) return absl::InvalidArgumentError("connect timeout must be positive");
  if (tls_cert_file.empty() != tls_key_file.empty())
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together");
  if (!tls_cert_file.empty() && !tls())
    return absl::InvalidArgumentError("--tls-cert needs --tls-ca (mutual TLS is TLS)");
  if (!tls_server_name.empty() && !tls()) return absl::InvalidArgumentError("--tls-server-name needs --tls-ca");
  if (max_receive_mb < 1 || max_receive_mb > 1024)
    return absl::InvalidArgumentError("--max-receive-mb must lie in [1, 1024]");
  if (!(keepalive_time_s == 0.0 || (keepalive_time_s >= 10.0 && keepalive_time_s <= 86400.0))) {
    return absl::InvalidArgumentError(
        "--keepalive-s must be 0 (off) or lie in [10, 86400] (servers refuse faster pings)");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> Connect(const ConnectionOptions& options) {
  MARRT_RETURN_IF_ERROR(options.Check());
  MARRT_ASSIGN_OR_RETURN(std::shared_ptr<grpc::ChannelCredentials> credentials, Credentials(options));
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_receive_mb << 20);
  if (options.keepalive_time_s > 0.0) {
    args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, static_cast<int>(std::lround(options.keepalive_time_s * 1000.0)));
    args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  }
  if (!options.tls_server_name.empty()) args.SetSslTargetNameOverride(options.tls_server_name);
  if (options.own_connection) args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> interceptors;
  if (!options.token_file.empty()) {
    MARRT_ASSIGN_OR_RETURN(std::string token, ReadToken(options.token_file));
    interceptors.push_back(std::make_unique<BearerInterceptorFactory>(std::move(token)));
  }
  std::shared_ptr<grpc::Channel> channel = grpc::experimental::CreateCustomChannelWithInterceptors(
      options.address, credentials, args, std::move(interceptors));
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(options.connect_timeout_s * 1000));
  if (!channel->WaitForConnected(deadline)) {
    return absl::UnavailableError(absl::StrCat("cannot connect to marrt-server at ", options.address, " within ",
                                               options.connect_timeout_s, " s",
                                               options.tls() ? " (TLS: is the server serving TLS, and does its "
                                                               "certificate match --tls-ca and the name?)"
                                                             : ""));
  }
  return channel;
}

absl::StatusOr<std::string> CheckHealth(const ConnectionOptions& options, const std::string& service) {
  MARRT_ASSIGN_OR_RETURN(std::shared_ptr<grpc::Channel> channel, Connect(options));
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<int64_t>(options.connect_timeout_s * 1000)));
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status status = stub->Check(&context, request, &response);
  if (!status.ok()) {
    return absl::UnavailableError(absl::StrCat("health check of ", options.address, ": ", status.error_message()));
  }
  return grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status());
}

}  // namespace marrt::client
