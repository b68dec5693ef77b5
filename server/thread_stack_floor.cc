// marrt-server only: no thread gets less than 1 MiB of stack. glibc carves each thread's static
// TLS out of the stack size its creator asks for, and this process carries a large one (Mesa's
// llvmpipe, OpenCV, gRPC, ...). civetweb (the WebSocket side and the metrics page) starts its
// workers with a fixed 100 KiB, which that TLS leaves too small: its first vsnprintf of a
// response header overflowed and killed the server. Interposing pthread_attr_setstacksize
// raises such requests to the floor and leaves larger ones alone.
#include <dlfcn.h>
#include <pthread.h>

#include <algorithm>
#include <cstddef>

namespace {
constexpr size_t kMinThreadStack = size_t{1} << 20;
using SetStackSize = int (*)(pthread_attr_t*, size_t);
}  // namespace

extern "C" int pthread_attr_setstacksize(pthread_attr_t* attr, size_t size) {
  static const auto next = reinterpret_cast<SetStackSize>(dlsym(RTLD_NEXT, "pthread_attr_setstacksize"));
  return next(attr, std::max(size, kMinThreadStack));
}
