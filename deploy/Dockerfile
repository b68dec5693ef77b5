# marrt-server image. Multi-stage: build with the full toolchain, run on the runtime libraries
# only. Both stages install packages through deploy/install-deps.sh, the project's one list.
#   docker build -t marrt -f deploy/Dockerfile .
#   docker run --rm -p 50051:50051 marrt
FROM debian:12 AS build
WORKDIR /src
COPY deploy/install-deps.sh deploy/install-deps.sh
RUN deploy/install-deps.sh --image-build && rm -rf /var/lib/apt/lists/*
COPY . .
RUN rm -rf build && deploy/build.sh Release -DMARRT_BUILD_TESTS=OFF -DMARRT_BUILD_BENCHMARKS=OFF

FROM debian:12
COPY deploy/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh
COPY --from=build /src/build/bin/marrt-server /src/build/bin/marrt-client /usr/local/bin/
# --http-listen with TLS loads these next to the binary (<bin>/../lib/marrt; server/service/civetweb_openssl3/)
COPY --from=build /src/build/lib/marrt /usr/local/lib/marrt
# the browser client --http-listen serves at / (<bin>/../share/marrt/web; client/web/)
COPY --from=build /src/build/share/marrt /usr/local/share/marrt
COPY deploy/container-entrypoint.sh /usr/local/bin/marrt-entrypoint
RUN useradd --system --uid 10001 --no-create-home marrt
USER marrt
# gRPC, Prometheus metrics (/metrics), and the browser page with its WebSocket (/ and /v1/track).
EXPOSE 50051 9464 8080
# TLS and tokens from what is mounted: /etc/marrt/tls/{tls.crt,tls.key[,client-ca.crt,ca.crt]},
# /etc/marrt/tokens (see deploy/container-entrypoint.sh).
# gRPC health (grpc.health.v1): `marrt-client --check-health` exits 0 when SERVING.
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s CMD ["marrt-entrypoint", "health"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["marrt-entrypoint"]
