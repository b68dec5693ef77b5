# Support shared by the service and end-to-end tests.
marrt_add_library(marrt_test_certificates SRCS test_certificates.cc)
marrt_add_library(marrt_test_loopback_service SRCS loopback_service.cc DEPS marrt_service)
