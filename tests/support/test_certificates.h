// Throwaway TLS material for tests, made once per process by openssl in a temp dir: a CA, a
// server certificate for 127.0.0.1 and localhost and a client certificate that CA signed, and
// a second CA with a client certificate of its own (P-256 keys, valid for two days).
// Files: ca.pem ca.key server.pem server.key client.pem client.key other_ca.pem other.pem
// other.key; openssl's output in openssl.log.
#pragma once

#include <filesystem>
#include <string>

namespace marrt::testing {

class TestCertificates {
 public:
  static const TestCertificates& Get();
  bool ok() const { return ok_; }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Pem(const std::string& name) const;

 private:
  TestCertificates();
  std::filesystem::path dir_;
  bool ok_ = false;
};

}  // namespace marrt::testing
