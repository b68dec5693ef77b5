# The balancer of deploy/compose.yaml: Debian's nginx with compose/nginx.conf (gRPC, session
# affinity on x-marrt-session), run as an unprivileged user.
FROM debian:12
RUN apt-get update && apt-get install -y --no-install-recommends nginx && rm -rf /var/lib/apt/lists/*
COPY deploy/compose/nginx.conf /etc/nginx/nginx.conf
RUN useradd --system --uid 10002 --no-create-home balancer
USER balancer
EXPOSE 50051
STOPSIGNAL SIGQUIT
ENTRYPOINT ["nginx", "-g", "daemon off;"]
