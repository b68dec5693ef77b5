#include "tests/support/test_certificates.h"

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iterator>

namespace marrt::testing {

const TestCertificates& TestCertificates::Get() {
  static TestCertificates* certs = new TestCertificates();
  return *certs;
}

std::string TestCertificates::Pem(const std::string& name) const {
  std::ifstream in(dir_ / name, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TestCertificates::TestCertificates() {
  const char* tmp = std::getenv("TMPDIR");
  dir_ = std::filesystem::path(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") /
         ("marrt_certs_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir_);
  std::filesystem::create_directories(dir_);
  std::ofstream(dir_ / "server.ext") << "subjectAltName=DNS:localhost,IP:127.0.0.1\n";
  const std::string key = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
  const std::string sign = "-days 2 -CAcreateserial";
  const std::string script =
      "set -e; cd '" + dir_.string() + "'; " + "openssl req -x509 " + key +
      " -keyout ca.key -out ca.pem -days 2 -subj '/CN=marrt test CA'; " + "openssl req " + key +
      " -keyout server.key -out server.csr -subj '/CN=localhost'; " +
      "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key " + sign + " -out server.pem -extfile server.ext; " +
      "openssl req " + key + " -keyout client.key -out client.csr -subj '/CN=marrt test client'; " +
      "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key " + sign + " -out client.pem; " +
      "openssl req -x509 " + key + " -keyout other_ca.key -out other_ca.pem -days 2 -subj '/CN=other CA'; " +
      "openssl req " + key + " -keyout other.key -out other.csr -subj '/CN=stranger'; " +
      "openssl x509 -req -in other.csr -CA other_ca.pem -CAkey other_ca.key " + sign + " -out other.pem";
  std::ofstream(dir_ / "make.sh") << script << "\n";
  ok_ =
      std::system(
          ("bash '" + (dir_ / "make.sh").string() + "' > '" + (dir_ / "openssl.log").string() + "' 2>&1").c_str()) == 0;
}

}  // namespace marrt::testing
