/* Loaded by marrt-server before civetweb starts TLS (websocket_gateway.cc). Debian 12's civetweb
 * 1.15 loads OpenSSL at run time, by the unversioned names libssl.so and libcrypto.so, and looks
 * up SSL_get_peer_certificate, which OpenSSL 3 turned into a macro for SSL_get1_peer_certificate
 * (civetweb/civetweb#1334): the lookup finds nothing and every TLS connection calls a null
 * pointer. This library carries the soname libssl.so, so civetweb's dlopen("libssl.so") finds it
 * already loaded; the one function it adds has the same reference counting as the macro, and
 * every other name resolves in libssl.so.3, which it links. */
#include <openssl/ssl.h>

#undef SSL_get_peer_certificate
X509* SSL_get_peer_certificate(const SSL* ssl) { return SSL_get1_peer_certificate(ssl); }
