/* The soname libcrypto.so over libcrypto.so.3, for civetweb's dlopen("libcrypto.so") on machines
 * without libssl-dev (the container image): see ssl_compat.c. It adds nothing of its own. */
#include <openssl/crypto.h>

unsigned long marrt_civetweb_crypto_version(void) { return OpenSSL_version_num(); }
