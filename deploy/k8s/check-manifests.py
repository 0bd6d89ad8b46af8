#!/usr/bin/env python3
"""Checks deploy/k8s/ without a cluster: every file parses as YAML, the
kustomization lists every manifest, and the fields the deployment relies on
hold together (selectors match pod labels; each service has a Deployment
with readiness and liveness probes on its health; volumes name the
ConfigMaps, Secrets and claims that exist or are documented; the DDS peers
are headless Services of pods; the ConfigMap's DDS XML is
deploy/dds/cyclonedds-unicast.xml and parses; the store is a StatefulSet
with a claim template). Prints one line per problem and exits 1 if any,
else one summary line and 0.
    python3 deploy/k8s/check-manifests.py
"""
import pathlib
import sys
import xml.etree.ElementTree as ET

import yaml

HERE = pathlib.Path(__file__).resolve().parent
SERVICES = ["perception", "learning", "motion", "devices", "gateway"]
# Secrets the operator creates (deploy/README.md), not shipped here.
OPERATOR_SECRETS = {"pbd-store": {"password"}, "pbd-gateway-tokens": {"tokens"}}
problems = []


def fail(msg):
    problems.append(msg)


def load():
    docs = {}
    kust = yaml.safe_load((HERE / "kustomization.yaml").read_text())
    files = sorted(p.name for p in HERE.glob("*.yaml") if p.name != "kustomization.yaml")
    if sorted(kust.get("resources", [])) != files:
        fail(f"kustomization.yaml resources {kust.get('resources')} != manifests {files}")
    for name in files:
        for doc in yaml.safe_load_all((HERE / name).read_text()):
            if doc is None:
                continue
            for field in ("apiVersion", "kind", "metadata"):
                if field not in doc:
                    fail(f"{name}: a document without {field}")
            key = (doc.get("kind"), doc["metadata"].get("name"))
            if key in docs:
                fail(f"{name}: {key} defined twice")
            docs[key] = doc
    return docs


def check_probe(where, probe, service):
    if not probe:
        fail(f"{where}: no probe")
        return
    if service == "gateway":
        http = probe.get("httpGet", {})
        if http.get("path") != "/v1/health":
            fail(f"{where}: gateway probe is not GET /v1/health: {probe}")
    else:
        cmd = probe.get("exec", {}).get("command", [])
        if cmd[:2] != [f"pbd-{service}", "--health-check"]:
            fail(f"{where}: probe does not run pbd-{service} --health-check: {cmd}")
    if probe.get("timeoutSeconds", 1) < 2:
        fail(f"{where}: probe timeout below the health check's own")


def main():
    docs = load()
    configmaps = {n: d for (k, n), d in docs.items() if k == "ConfigMap"}
    claims = {n for (k, n) in docs if k == "PersistentVolumeClaim"}
    services = {n: d for (k, n), d in docs.items() if k == "Service"}

    dds = configmaps.get("pbd-dds", {}).get("data", {}).get("cyclonedds.xml")
    want = (HERE.parent / "dds" / "cyclonedds-unicast.xml").read_text()
    if dds is None:
        fail("ConfigMap pbd-dds has no cyclonedds.xml")
    else:
        if dds != want:
            fail("ConfigMap pbd-dds differs from deploy/dds/cyclonedds-unicast.xml")
        root = ET.fromstring(dds.encode())
        ns = "{https://cdds.io/config}"
        if root.find(f".//{ns}AllowMulticast").text.strip() != "false":
            fail("the Kubernetes DDS configuration allows multicast")
        if not root.findall(f".//{ns}Peer"):
            fail("the Kubernetes DDS configuration lists no peers")

    for svc in SERVICES:
        dep = docs.get(("Deployment", f"pbd-{svc}"))
        if dep is None:
            fail(f"no Deployment pbd-{svc}")
            continue
        spec = dep["spec"]
        tmpl = spec["template"]
        labels = tmpl["metadata"].get("labels", {})
        for k, v in spec["selector"]["matchLabels"].items():
            if labels.get(k) != v:
                fail(f"Deployment pbd-{svc}: selector {k}={v} does not match the pod labels")
        pod = tmpl["spec"]
        if not pod.get("securityContext", {}).get("runAsNonRoot"):
            fail(f"Deployment pbd-{svc}: not runAsNonRoot")
        (c,) = pod["containers"]
        where = f"Deployment pbd-{svc}"
        check_probe(where + " readiness", c.get("readinessProbe"), svc)
        check_probe(where + " liveness", c.get("livenessProbe"), svc)
        env = {e["name"]: e for e in c.get("env", [])}
        for need in ("PBD_DDS_DOMAIN", "CYCLONEDDS_URI"):
            if need not in env:
                fail(f"{where}: no {need}")
        if svc in ("learning", "motion", "gateway"):
            url = env.get("PBD_STORE_URL", {}).get("value", "")
            if not url.startswith("postgresql:") or "host=pbd-store" not in url:
                fail(f"{where}: PBD_STORE_URL does not name the PostgreSQL Service pbd-store: {url!r}")
            if "$(PBD_STORE_PASSWORD)" in url and list(env).index("PBD_STORE_PASSWORD") > list(env).index("PBD_STORE_URL"):
                fail(f"{where}: PBD_STORE_PASSWORD must come before PBD_STORE_URL to be expanded")
        peers = sorted(e["value"] for n, e in env.items() if n.startswith("PBD_DDS_PEER_"))
        if peers != sorted(f"pbd-{s}-dds" for s in SERVICES):
            fail(f"{where}: DDS peers {peers} are not the five services' headless Services")
        for p in peers:
            s = services.get(p)
            if s is None or s["spec"].get("clusterIP") != "None" or not s["spec"].get("publishNotReadyAddresses"):
                fail(f"{where}: DDS peer {p} is not a headless Service publishing not-ready pods")
        vols = {v["name"]: v for v in pod.get("volumes", [])}
        mounts = {m["name"]: m for m in c.get("volumeMounts", [])}
        for m in mounts:
            if m not in vols:
                fail(f"{where}: mount {m} has no volume")
        for n, v in vols.items():
            if "configMap" in v and v["configMap"]["name"] not in configmaps:
                fail(f"{where}: volume {n}: no ConfigMap {v['configMap']['name']}")
            if "persistentVolumeClaim" in v and v["persistentVolumeClaim"]["claimName"] not in claims:
                fail(f"{where}: volume {n}: no claim {v['persistentVolumeClaim']['claimName']}")
            if "secret" in v and v["secret"]["secretName"] not in OPERATOR_SECRETS:
                fail(f"{where}: volume {n}: unknown Secret {v['secret']['secretName']}")
        uri = env["CYCLONEDDS_URI"].get("value", "")
        dds_mount = mounts.get("dds", {}).get("mountPath", "")
        if not dds_mount or not uri.startswith(f"file://{dds_mount}/"):
            fail(f"{where}: CYCLONEDDS_URI {uri} is not in the mounted ConfigMap pbd-dds ({dds_mount})")
        if svc in ("gateway", "learning", "perception", "devices") and "jobs" not in mounts:
            fail(f"{where}: jobs.dir volume not mounted")
        for e in env.values():
            ref = e.get("valueFrom", {})
            if "secretKeyRef" in ref:
                r = ref["secretKeyRef"]
                if r["key"] not in OPERATOR_SECRETS.get(r["name"], set()):
                    fail(f"{where}: unknown secret key {r}")
            if "configMapKeyRef" in ref:
                r = ref["configMapKeyRef"]
                if r["key"] not in configmaps.get(r["name"], {}).get("data", {}):
                    fail(f"{where}: no ConfigMap key {r}")

    gw = services.get("pbd-gateway")
    gw_dep = docs.get(("Deployment", "pbd-gateway"))
    if gw is None:
        fail("no Service pbd-gateway")
    elif gw_dep:
        ports = {p["name"] for p in gw_dep["spec"]["template"]["spec"]["containers"][0].get("ports", [])}
        for p in gw["spec"]["ports"]:
            if p["targetPort"] not in ports:
                fail(f"Service pbd-gateway: targetPort {p['targetPort']} is not a gateway container port")
        if gw["spec"]["selector"] != gw_dep["spec"]["selector"]["matchLabels"]:
            fail("Service pbd-gateway does not select the gateway pods")

    st = docs.get(("StatefulSet", "pbd-store"))
    if st is None:
        fail("no StatefulSet pbd-store")
    else:
        if not st["spec"].get("volumeClaimTemplates"):
            fail("StatefulSet pbd-store has no volume claim template")
        c = st["spec"]["template"]["spec"]["containers"][0]
        for p in ("readinessProbe", "livenessProbe"):
            if "pg_isready" not in c.get(p, {}).get("exec", {}).get("command", []):
                fail(f"StatefulSet pbd-store: {p} is not pg_isready")
        if ("Service", "pbd-store") not in docs:
            fail("no Service pbd-store")

    for p in problems:
        print(f"check-manifests: {p}")
    if problems:
        return 1
    kinds = sorted({k for k, _ in docs})
    print(f"check-manifests: {len(docs)} objects ({', '.join(kinds)}) hold together")
    return 0


if __name__ == "__main__":
    sys.exit(main())
