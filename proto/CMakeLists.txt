# The wire contract, compiled once into marrt_proto (messages + gRPC stubs). Only the service,
# the client and their tests link it; the pipeline core never does.
