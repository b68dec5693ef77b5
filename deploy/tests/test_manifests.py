"""The Kubernetes manifests (deploy/k8s) and the compose file (deploy/compose.yaml) checked against
the server and image they deploy, since no cluster runs here: every flag they pass is one the
binaries have; the probes ask the health services the server really serves (liveness SERVING,
readiness on ""), on the port the entrypoint listens on; the grace periods outlast the drain;
the pod runs as the image's user on a read-only root; the Service, Ingress and autoscaler name
what exists (the Deployment, its ports, a metric the server exports); and the balancer hashes on
the header clients send."""

import os
import re
import subprocess
import urllib.request

import grpc
import pytest
import yaml
from harness import ServerProcess, find_bin_dir

DEPLOY = os.path.join(os.path.dirname(__file__), "..")
K8S = os.path.join(DEPLOY, "k8s")


def load_all(path):
    with open(path) as f:
        return [doc for doc in yaml.safe_load_all(f) if doc]


def k8s_objects():
    objects = {}
    for name in sorted(os.listdir(K8S)):
        if name.endswith(".yaml") and name not in ("kustomization.yaml", "prometheus-adapter-rule.yaml"):
            for doc in load_all(os.path.join(K8S, name)):
                objects.setdefault(doc["kind"], doc)  # the first of its kind (ingress.yaml has two)
    return objects


def flags_of(bin_dir, binary):
    """The flags `binary --helpfull` lists from its own main.cc, dashed."""
    text = subprocess.run([os.path.join(bin_dir, binary), "--helpfull"], capture_output=True, text=True,
                          timeout=30).stdout
    own = text.split("Flags from ")
    names = set()
    for section in own[1:]:
        if section.split(":", 1)[0].endswith(("server/main.cc", "client/main.cc")):
            names |= {n.replace("_", "-") for n in re.findall(r"^\s+--(\w+) \(", section, flags=re.M)}
    assert names, f"{binary} --helpfull lists no flags of its own"
    return names


def flag_args(args):
    return [a[2:].split("=")[0] for a in args if a.startswith("--")]


def arg_value(args, flag):
    return float(args[args.index(flag) + 1])


def entrypoint():
    with open(os.path.join(DEPLOY, "container-entrypoint.sh")) as f:
        return f.read()


@pytest.fixture(scope="module")
def bin_dir():
    return find_bin_dir()


@pytest.fixture(scope="module")
def objects():
    return k8s_objects()


@pytest.fixture(scope="module")
def container(objects):
    return objects["Deployment"]["spec"]["template"]["spec"]["containers"][0]


def test_kustomization_lists_every_manifest():
    listed = set(load_all(os.path.join(K8S, "kustomization.yaml"))[0]["resources"])
    present = {n for n in os.listdir(K8S) if n.endswith(".yaml")} - {"kustomization.yaml",
                                                                       "prometheus-adapter-rule.yaml"}
    assert listed == present


def test_the_deployment_passes_only_flags_the_server_has(container, bin_dir):
    unknown = set(flag_args(container["args"])) - flags_of(bin_dir, "marrt-server")
    assert not unknown, f"deploy/k8s/deployment.yaml passes flags marrt-server does not have: {unknown}"


def test_probes_ask_what_the_server_serves_through_a_drain(container, bin_dir, tmp_path):
    ports = {p["name"]: p["containerPort"] for p in container["ports"]}
    assert f"--listen 0.0.0.0:{ports['grpc']}" in entrypoint()
    assert f"--metrics-listen 0.0.0.0:{ports['metrics']}" in entrypoint()
    assert f"--http-listen 0.0.0.0:{ports['http']}" in entrypoint()
    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        assert container[probe]["grpc"]["port"] == ports["grpc"], probe
    assert container["readinessProbe"]["grpc"].get("service", "") == ""
    liveness = container["livenessProbe"]["grpc"]["service"]

    # The real server: both SERVING while up; on SIGTERM, with a stream open, readiness goes
    # NOT_SERVING while liveness stays SERVING (a liveness failure would kill a draining pod).
    server = ServerProcess(bin_dir, tmp_path / "server.log", "--shutdown-grace-s", "5")
    try:
        channel = grpc.insecure_channel(server.grpc)
        check = channel.unary_unary("/grpc.health.v1.Health/Check", request_serializer=lambda b: b,
                                    response_deserializer=lambda b: b)

        def status(service):  # HealthCheckRequest{service}, HealthCheckResponse{status}: 1 SERVING, 2 NOT_SERVING
            raw = service.encode()
            reply = check(b"\x0a" + bytes([len(raw)]) + raw if raw else b"", timeout=5)
            return reply[1] if len(reply) >= 2 and reply[0] == 0x08 else 0

        assert status("") == 1 and status(liveness) == 1
        from marrt.v1 import marrt_pb2 as pb
        from marrt.v1 import marrt_pb2_grpc as pb_grpc
        import threading
        hold = threading.Event()

        def requests():
            yield pb.TrackRequest(open=pb.SessionOpen(camera=pb.CameraModel(
                width=64, height=48, fx=60, fy=60, cx=31.5, cy=23.5)))
            hold.wait(20)

        stream = pb_grpc.MarrtServiceStub(channel).Track(requests(), timeout=30)
        assert next(stream).HasField("started")
        server.process.terminate()
        assert next(stream).HasField("draining")
        assert status("") == 2
        assert status(liveness) == 1
        hold.set()
        for _ in stream:
            pass
        channel.close()
    finally:
        server.stop()


def test_grace_periods_outlast_the_drain(objects, container):
    pod = objects["Deployment"]["spec"]["template"]["spec"]
    grace = arg_value(container["args"], "--shutdown-grace-s")
    finish = 2  # what the server gives the last streams after the grace (server/main.cc kFinishTime)
    env = {e["name"]: e.get("value") for e in container.get("env", [])}
    drain_wait = float(env["MARRT_DRAIN_WAIT_S"])
    assert drain_wait >= grace + finish, "the preStop hook would stop waiting before the server is done"
    assert pod["terminationGracePeriodSeconds"] > drain_wait + 1, "the kubelet would kill a draining pod"
    assert container["lifecycle"]["preStop"]["exec"]["command"] == ["marrt-entrypoint", "drain"]
    assert 'if [ "${1:-}" = "drain" ]' in entrypoint()
    assert objects["Deployment"]["spec"]["strategy"]["rollingUpdate"]["maxUnavailable"] == 0


def test_the_pod_runs_unprivileged_on_a_read_only_root(objects, container):
    pod = objects["Deployment"]["spec"]["template"]["spec"]
    with open(os.path.join(DEPLOY, "Dockerfile")) as f:
        uid = int(re.search(r"useradd .*--uid (\d+)", f.read()).group(1))
    assert pod["securityContext"]["runAsNonRoot"] is True
    assert pod["securityContext"]["runAsUser"] == uid
    assert container["securityContext"]["readOnlyRootFilesystem"] is True
    assert container["securityContext"]["allowPrivilegeEscalation"] is False
    assert container["securityContext"]["capabilities"]["drop"] == ["ALL"]
    mounts = {m["mountPath"]: m["name"] for m in container["volumeMounts"]}
    volumes = {v["name"]: v for v in pod["volumes"]}
    assert "emptyDir" in volumes[mounts["/tmp"]], "a read-only root needs a writable /tmp"
    for kind in ("requests", "limits"):
        assert {"cpu", "memory"} <= set(container["resources"][kind]), kind


def test_service_ingress_and_autoscaler_name_what_exists(objects, container, bin_dir, tmp_path):
    deployment, service = objects["Deployment"], objects["Service"]
    labels = deployment["spec"]["template"]["metadata"]["labels"]
    assert all(labels.get(k) == v for k, v in service["spec"]["selector"].items())
    port_names = {p["name"] for p in container["ports"]}
    assert {p["targetPort"] for p in service["spec"]["ports"]} <= port_names

    ingress = objects["Ingress"]
    annotations = ingress["metadata"]["annotations"]
    assert annotations["nginx.ingress.kubernetes.io/backend-protocol"] == "GRPC"
    assert annotations["nginx.ingress.kubernetes.io/upstream-hash-by"] == "$http_x_marrt_session"
    backend = ingress["spec"]["rules"][0]["http"]["paths"][0]["backend"]["service"]
    assert backend["name"] == service["metadata"]["name"]
    assert backend["port"]["name"] in {p["name"] for p in service["spec"]["ports"]}
    # Browsers: the page and its WebSocket, hashed on the session query parameter.
    web = [d for d in load_all(os.path.join(K8S, "ingress.yaml")) if d["metadata"]["name"] == "marrt-server-web"]
    assert len(web) == 1
    assert web[0]["metadata"]["annotations"]["nginx.ingress.kubernetes.io/upstream-hash-by"] == "$arg_session"
    web_backend = web[0]["spec"]["rules"][0]["http"]["paths"][0]["backend"]["service"]
    assert web_backend["name"] == service["metadata"]["name"]
    assert web_backend["port"]["name"] == "http" and "http" in {p["name"] for p in service["spec"]["ports"]}

    hpa = objects["HorizontalPodAutoscaler"]
    assert hpa["spec"]["scaleTargetRef"]["kind"] == "Deployment"
    assert hpa["spec"]["scaleTargetRef"]["name"] == deployment["metadata"]["name"]
    metric = hpa["spec"]["metrics"][0]["pods"]["metric"]["name"]
    rule = load_all(os.path.join(K8S, "prometheus-adapter-rule.yaml"))[0]["rules"]["custom"][0]
    assert metric in rule["seriesQuery"]
    assert objects["PodDisruptionBudget"]["spec"]["selector"]["matchLabels"] == deployment["spec"]["selector"][
        "matchLabels"]
    # The metric is one the server exports, a gauge.
    server = ServerProcess(bin_dir, tmp_path / "server.log", "--metrics-listen", "127.0.0.1:0")
    try:
        page = urllib.request.urlopen(f"http://127.0.0.1:{server.metrics}/metrics", timeout=10).read().decode()
    finally:
        server.stop()
    assert f"# TYPE {metric} gauge" in page


def test_compose_replicas_match_the_balancer_and_the_binaries(bin_dir):
    compose = load_all(os.path.join(DEPLOY, "compose.yaml"))[0]
    services = compose["services"]
    with open(os.path.join(DEPLOY, "compose", "nginx.conf")) as f:
        conf = f.read()
    assert "hash $http_x_marrt_session consistent;" in conf
    assert "hash $arg_session consistent;" in conf
    assert sorted(re.findall(r"^\s*server (\S+):8080", conf, flags=re.M)) == sorted(
        re.findall(r"^\s*server (\S+):50051", conf, flags=re.M))
    upstreams = re.findall(r"^\s*server (\S+):50051", conf, flags=re.M)
    replicas = [name for name, s in services.items() if s.get("image") == "marrt:dev" and "entrypoint" not in s]
    assert sorted(upstreams) == sorted(replicas) == sorted(services[n]["hostname"] for n in replicas)
    server_flags, client_flags = flags_of(bin_dir, "marrt-server"), flags_of(bin_dir, "marrt-client")
    for name in replicas:
        command = services[name]["command"]
        assert set(flag_args(command)) <= server_flags, name
        stop_s = float(services[name]["stop_grace_period"].rstrip("s"))
        assert stop_s > arg_value(command, "--shutdown-grace-s") + 2, f"{name} would be killed while it drains"
    assert set(flag_args(services["demo-client"]["command"])) <= client_flags
    with open(os.path.join(DEPLOY, "compose", "balancer.Dockerfile")) as f:
        assert "COPY deploy/compose/nginx.conf /etc/nginx/nginx.conf" in f.read()
