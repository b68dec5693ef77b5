// Linked into every test under ThreadSanitizer only (MARRT_TSAN, deploy/sanitize.sh tsan).
// Debian's OpenCV runs cv::parallel_for_ on an uninstrumented TBB pool, so TSan cannot see that
// a parallel loop's stripes finish before the loop returns and reports every later read of what
// they wrote. With OpenCV serial, each stripe runs on the calling thread: every access of marrt's
// own threads stays checked and nothing needs a suppression.
#include <opencv2/core/utility.hpp>

namespace {
const bool kOpenCvIsSerial = [] {
  cv::setNumThreads(0);
  return true;
}();
}  // namespace
