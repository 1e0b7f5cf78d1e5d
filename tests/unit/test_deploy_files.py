"""The deploy files (Docker is not run here): they parse, every command they run exists in the CLI,
ports and host names agree, the Zenoh configs load (strict schema) and TLS + access control work."""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from pushlab.cli import build_parser
from pushlab.health import build_parser as health_parser

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "deploy"
COMPOSE = DEPLOY / "compose.yaml"
K8S = DEPLOY / "k8s"
ROUTER = DEPLOY / "zenoh" / "router.json5"
CLIENT = DEPLOY / "zenoh" / "client.json5"
TEXT_FILES = [*DEPLOY.rglob("*.yaml"), *DEPLOY.rglob("*.json5"), DEPLOY / "Dockerfile",
              DEPLOY / "zenoh" / "make-certs.sh", ROOT / "docs" / "deploy.md"]
PLACEHOLDERS = {"POD_NAME": "pushlab-sim-5d8f9-x2x4z", "POD_IP": "127.0.0.1"}


def compose() -> dict:
    return yaml.safe_load(COMPOSE.read_text())


def k8s_docs() -> list[dict]:
    return [d for f in sorted(K8S.glob("*.yaml")) for d in yaml.safe_load_all(f.read_text()) if d]


def containers() -> list[dict]:
    return [c for d in k8s_docs() if d["kind"] == "Deployment" for c in d["spec"]["template"]["spec"]["containers"]]


def zenoh_conf(path_or_text: Path | str):
    zenoh = pytest.importorskip("zenoh")
    if isinstance(path_or_text, Path):
        return zenoh.Config.from_file(str(path_or_text))
    return zenoh.Config.from_json5(path_or_text)


def k8s_client_json5() -> str:
    [cm] = [d for d in k8s_docs() if d["kind"] == "ConfigMap" and d["metadata"]["name"] == "pushlab-zenoh"]
    return cm["data"]["zenoh.json5"]


def endpoint(e: str) -> tuple[str, str, int]:
    proto, _, rest = e.partition("/")
    host, _, port = rest.rpartition(":")
    return proto, host, int(port)


def expand(args: list[str], env: dict) -> list[str]:
    """Kubernetes ``$(VAR)`` expansion (only variables defined in the container's env)."""
    def sub(m: re.Match) -> str:
        assert m.group(1) in env, f"$({m.group(1)}) is not in the container's env"
        return PLACEHOLDERS[m.group(1)]

    return [re.sub(r"\$\((\w+)\)", sub, a) for a in args]


def check_pushlab(argv: list[str]) -> None:
    args = build_parser().parse_args(argv)
    assert getattr(args, "func", None) is not None, f"{argv} is not a runnable pushlab command"


def check_health(argv: list[str]) -> None:
    assert argv[:3] == ["python", "-m", "pushlab.health"], argv
    health_parser().parse_args(argv[3:])


# ------------------------------------------------------------------------------ parse
def test_yaml_parses():
    assert set(compose()["services"]) >= {"zenoh", "sim-1", "sim-2", "controller", "classifier", "recorder"}
    kinds = sorted(d["kind"] for d in k8s_docs())
    assert kinds.count("Deployment") == 5 and "Service" in kinds and "PersistentVolumeClaim" in kinds


def test_kustomization_lists_every_manifest():
    kust = yaml.safe_load((K8S / "kustomization.yaml").read_text())
    assert sorted(kust["resources"]) == sorted(p.name for p in K8S.glob("*.yaml") if p.name != "kustomization.yaml")


def test_zenoh_configs_load_with_the_strict_schema():
    for conf in (zenoh_conf(ROUTER), zenoh_conf(CLIENT), zenoh_conf(k8s_client_json5())):
        assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    router = zenoh_conf(ROUTER)
    assert json.loads(router.get_json("mode")) == "router"
    assert json.loads(router.get_json("access_control/enabled")) is True
    assert json.loads(router.get_json("access_control/default_permission")) == "deny"
    assert json.loads(router.get_json("transport/link/tls/enable_mtls")) is True


# ------------------------------------------------------------------------------ commands
def test_compose_commands_exist_in_the_cli():
    services = compose()["services"]
    ours = {n: s for n, s in services.items() if str(s.get("image", "")).startswith("pushlab:")}
    assert set(ours) >= {"sim-1", "sim-2", "controller", "classifier", "recorder", "dataset", "train"}
    for s in ours.values():
        check_pushlab(s["command"])
        if "healthcheck" in s:
            test = s["healthcheck"]["test"]
            assert test[0] == "CMD"
            check_health(test[1:])
    assert services["zenoh"]["image"].startswith("eclipse/zenoh:")


def test_k8s_commands_exist_in_the_cli():
    for c in containers():
        env = {e["name"] for e in c.get("env", [])}
        if not c["image"].startswith("pushlab:"):
            continue
        check_pushlab(expand(c["args"], env))
        probe = c.get("livenessProbe", {}).get("exec")
        if probe:
            cmd = probe["command"]
            if cmd[:2] == ["sh", "-c"]:
                refs = set(re.findall(r"\$(\w+)", cmd[2]))
                assert refs <= env, refs - env
                cmd = shlex.split(re.sub(r"\$(\w+)", lambda m: PLACEHOLDERS[m.group(1)], cmd[2]))
                cmd = cmd[1:] if cmd[0] == "exec" else cmd
            check_health(cmd)


def test_sim_is_a_scalable_deployment_named_per_pod():
    [sim] = [d for d in k8s_docs() if d["kind"] == "Deployment" and d["metadata"]["name"] == "pushlab-sim"]
    assert sim["spec"]["replicas"] >= 2
    [c] = sim["spec"]["template"]["spec"]["containers"]
    assert c["args"][c["args"].index("--robot") + 1] == "$(POD_NAME)"
    from pushlab.transport.keys import check_robot_id

    check_robot_id(PLACEHOLDERS["POD_NAME"])


# ------------------------------------------------------------------------------ ports and names
def test_zenoh_ports_and_hosts_agree():
    router_eps = [endpoint(e) for e in json.loads(zenoh_conf(ROUTER).get_json("listen/endpoints"))]
    tls = [e for e in router_eps if e[0] == "tls"]
    assert len(tls) == 1
    _, router_host, port = tls[0]
    services = compose()["services"]
    assert services["zenoh"]["hostname"] == router_host == "zenoh"
    assert services["zenoh"]["ports"] == [f"127.0.0.1:{port}:{port}"]
    [compose_connect] = json.loads(zenoh_conf(CLIENT).get_json("connect/endpoints"))
    assert endpoint(compose_connect) == ("tls", "zenoh", port)
    [k8s_connect] = json.loads(zenoh_conf(k8s_client_json5()).get_json("connect/endpoints"))
    svc = next(d for d in k8s_docs() if d["kind"] == "Service" and d["metadata"]["name"] == "zenoh-router")
    assert endpoint(k8s_connect) == ("tls", "zenoh-router", port)
    svc_ports = {p["name"]: p["port"] for p in svc["spec"]["ports"]}
    [router_c] = [c for c in containers() if c["name"] == "zenohd"]
    container_ports = {p["name"]: p["containerPort"] for p in router_c["ports"]}
    listen = [endpoint(expand([a], {"POD_IP"})[0]) for a in router_c["args"][router_c["args"].index("--listen"):]
              if "/" in a]
    assert {(p, n) for p, _, n in listen} == {(p, n) for p, _, n in router_eps}
    assert svc_ports == container_ports == {"zenoh-tls": port}  # no plain-TCP port anywhere
    assert [e for e in router_eps if e[0] != "tls"] == []
    certs = (DEPLOY / "zenoh" / "make-certs.sh").read_text()
    assert re.search(r'NAMES=\$\{\*:-"zenoh zenoh-router"\}', certs)  # the router cert names both hosts


def test_router_rest_port_matches_its_health_checks():
    rest = json.loads(zenoh_conf(ROUTER).get_json("plugins/rest/http_port"))
    host, _, port = rest.rpartition(":")
    assert host == "127.0.0.1"
    compose_test = compose()["services"]["zenoh"]["healthcheck"]["test"]
    assert f"http://127.0.0.1:{port}/" in compose_test[-1]
    [router_c] = [c for c in containers() if c["name"] == "zenohd"]
    assert f"http://127.0.0.1:{port}/" in router_c["livenessProbe"]["exec"]["command"][-1]


def test_classifier_ports_agree():
    c = compose()["services"]["classifier"]
    cmd = c["command"]
    port = int(cmd[cmd.index("--port") + 1])
    assert cmd[cmd.index("--host") + 1] == c["hostname"]
    assert c["ports"] == [f"127.0.0.1:{port}:{port}"]
    assert c["healthcheck"]["test"][-1] == f"http://{c['hostname']}:{port}/livez"
    [k] = [x for x in containers() if x["name"] == "classifier"]
    assert int(k["args"][k["args"].index("--port") + 1]) == port
    assert {p["name"]: p["containerPort"] for p in k["ports"]} == {"http": port}
    svc = next(d for d in k8s_docs() if d["kind"] == "Service" and d["metadata"]["name"] == "pushlab-classifier")
    assert svc["spec"]["ports"][0]["targetPort"] == "http"


def test_volumes_for_models_recordings_datasets():
    assert set(compose()["volumes"]) == {"models", "recordings", "datasets"}
    rec = compose()["services"]["recorder"]
    assert "recordings:/data/recordings" in rec["volumes"]
    assert rec["command"][rec["command"].index("--out") + 1] == "/data/recordings"
    claims = {d["metadata"]["name"] for d in k8s_docs() if d["kind"] == "PersistentVolumeClaim"}
    assert claims == {"pushlab-models", "pushlab-recordings", "pushlab-datasets"}


def test_dockerfile_builds_from_the_repo_and_runs_pushlab():
    text = (DEPLOY / "Dockerfile").read_text()
    for src in re.findall(r"^COPY (?!--from)(.+) \S+$", text, re.M):
        for path in src.split():
            assert (ROOT / path).exists(), path
    assert 'ENTRYPOINT ["pushlab"]' in text
    assert compose()["services"]["sim-1"]["build"] == {"context": "..", "dockerfile": "deploy/Dockerfile"}


# ------------------------------------------------------------------------------ network rule
def test_no_literal_addresses_but_loopback():
    ipv4 = re.compile(r"(?<![\d.])(\d{1,3}(?:\.\d{1,3}){3})(?![\d.])")
    for f in TEXT_FILES:
        text = f.read_text()
        bad = {ip for ip in ipv4.findall(text) if ip != "127.0.0.1"}
        assert not bad, f"{f.relative_to(ROOT)}: {bad}"
        assert "[::" not in text, f"{f.relative_to(ROOT)} names an IPv6 literal"
        assert "--multicast-scouting" not in text


# ------------------------------------------------------------------------------ TLS + ACL, live
IDENTITIES = {"sim-1": "sim", "sim-2": "sim", "controller": "controller", "classifier": "classifier",
              "recorder": "recorder", "pushlab-sim": "sim", "pushlab-controller": "controller",
              "pushlab-classifier": "classifier", "pushlab-recorder": "recorder"}


def test_each_container_mounts_the_ca_and_its_own_identity_only():
    for name, svc in compose()["services"].items():
        mounts = [v for v in svc.get("volumes", []) if "/etc/zenoh/tls" in v]
        if name == "zenoh":
            assert sorted(m.split(":")[0] for m in mounts) == [
                "./zenoh/tls/ca.pem", "./zenoh/tls/router-key.pem", "./zenoh/tls/router.pem"]
        elif name in IDENTITIES:
            ident = IDENTITIES[name]
            assert sorted(m.split(":")[:2] for m in mounts) == [
                ["./zenoh/tls/ca.pem", "/etc/zenoh/tls/ca.pem"],
                [f"./zenoh/tls/{ident}-key.pem", "/etc/zenoh/tls/identity-key.pem"],
                [f"./zenoh/tls/{ident}.pem", "/etc/zenoh/tls/identity.pem"]], name
        else:
            assert mounts == [], name  # jobs talk to no one over Zenoh
    for d in k8s_docs():
        if d["kind"] != "Deployment":
            continue
        name = d["metadata"]["name"]
        [tls] = [v for v in d["spec"]["template"]["spec"]["volumes"] if v["name"] == "tls"]
        keys = sorted(i["key"] for i in tls["secret"]["items"])
        ident = "router" if name == "zenoh-router" else IDENTITIES[name]
        assert keys == sorted(["ca.pem", f"{ident}.pem", f"{ident}-key.pem"]), name
    certs = (DEPLOY / "zenoh" / "make-certs.sh").read_text()
    names = set(re.search(r'IDENTITIES="([^"]+)"', certs).group(1).split())
    assert names == {"sim", "controller", "operator", "viewer", "recorder", "classifier"}
    router = (DEPLOY / "zenoh" / "router.json5").read_text()
    assert {f"pushlab-{n}" for n in names} <= set(re.findall(r'cert_common_names: \["([^"]+)"\]', router))
    assert (DEPLOY / "zenoh" / ".gitignore").read_text().splitlines()[-1] == "tls/"


@pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl not installed")
def test_router_config_tls_and_access_control(tmp_path):
    """The router config with its certificates, on loopback: a sim's state reaches the controller
    and a viewer; the viewer's command reaches no one."""
    zenoh = pytest.importorskip("zenoh")
    from pushlab.transport.zenoh_config import free_port

    certs = tmp_path / "tls"
    subprocess.run(["sh", str(DEPLOY / "zenoh" / "make-certs.sh"), str(certs), "localhost"], check=True,
                   capture_output=True, timeout=60)
    port = free_port()

    def relocate(conf, cert: str | None = None) -> None:
        tls = {k: v for k, v in json.loads(conf.get_json("transport/link/tls")).items() if v is not None}
        tls = {k: v.replace("/etc/zenoh/tls", str(certs)) if isinstance(v, str) else v for k, v in tls.items()}
        if cert:
            tls["connect_certificate"], tls["connect_private_key"] = f"{certs}/{cert}.pem", f"{certs}/{cert}-key.pem"
        assert not cert or tls["connect_certificate"] == f"{certs}/{cert}.pem"
        conf.insert_json5("transport/link/tls", json.dumps(tls))

    router = zenoh_conf(ROUTER)
    router.insert_json5("listen/endpoints", json.dumps([f"tls/localhost:{port}"]))
    router.insert_json5("plugins", "{}")
    relocate(router)

    def client(cert: str):
        c = zenoh_conf(CLIENT)
        c.insert_json5("connect/endpoints", json.dumps([f"tls/localhost:{port}"]))
        relocate(c, cert)
        return zenoh.open(c)

    with zenoh.open(router), client("sim") as a, client("controller") as b, client("viewer") as viewer:
        got_b: list[str] = []
        got_viewer: list[str] = []
        b.declare_subscriber("pushlab/*/state", lambda s: got_b.append(str(s.key_expr)))
        a.declare_subscriber("pushlab/*/command", lambda s: got_b.append(str(s.key_expr)))
        viewer.declare_subscriber("pushlab/**", lambda s: got_viewer.append(str(s.key_expr)))
        time.sleep(0.5)
        a.put("pushlab/r1/state", b"{}")
        viewer.put("pushlab/r1/command", b"{}")  # a viewer may not command a robot
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and not ("pushlab/r1/state" in got_b and "pushlab/r1/state" in got_viewer):
            time.sleep(0.05)
        time.sleep(0.3)
    assert got_b == ["pushlab/r1/state"]
    assert "pushlab/r1/state" in got_viewer
