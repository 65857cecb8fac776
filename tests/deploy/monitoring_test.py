#!/usr/bin/env python3
"""The monitoring files in deploy/monitoring/ against the real programs: every metric the alert
rules and the Grafana dashboard name is one emotion-server or emotion-web exports, the rules and
the dashboard are well formed, and the compose profiles mount files that exist and scrape the
ports the programs are told to serve metrics on. And the programs' log lines: their stable keys
(docs/operations.md, "Logs"), on standard error when it is not the journal's stream.

usage: monitoring_test.py BUILD_DIR SOURCE_DIR"""

import json
import os
import re
import subprocess
import sys
import tempfile
import time
import urllib.request

import yaml

BUILD, SOURCE = sys.argv[1], sys.argv[2]
MONITORING = os.path.join(SOURCE, "deploy", "monitoring")
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAILED: " + what)


def start(argv, log_path, pattern):
    """Starts a program and waits for `pattern` (one group: a port) in its log."""
    log = open(log_path, "w")
    # A journal stream that is not our standard error: the lines must still come here.
    env = dict(os.environ, JOURNAL_STREAM="1:1")
    process = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env)
    for _ in range(200):
        with open(log_path) as f:
            found = re.search(pattern, f.read())
        if found:
            return process, int(found.group(1))
        if process.poll() is not None:
            break
        time.sleep(0.05)
    with open(log_path) as f:
        sys.exit("did not start: " + " ".join(argv) + "\n" + f.read())


def exported(port):
    """The metric families /metrics on 127.0.0.1:port declares, with their types."""
    body = urllib.request.urlopen("http://127.0.0.1:%d/metrics" % port, timeout=10).read().decode()
    return dict(re.findall(r"^# TYPE (\S+) (\S+)$", body, re.M))


def named(expr):
    """The emotion metrics an expression names, as their families (no _bucket, _count, _sum)."""
    names = set()
    for name in re.findall(r"\bemotion_[a-z_]+", expr):
        names.add(re.sub(r"_(bucket|count|sum)$", "", name))
    return names


with tempfile.TemporaryDirectory() as tmp:
    server, _ = start([os.path.join(BUILD, "server", "emotion-server"), "--db",
                       os.path.join(tmp, "emotion.db"), "--listen", "127.0.0.1:0",
                       "--port-file", os.path.join(tmp, "port"), "--metrics-listen", "127.0.0.1:0",
                       "--insecure-fast-password-hashing"],
                      os.path.join(tmp, "server.log"), r"metrics on port (\d+)")
    try:
        server_metrics = None
        for _ in range(100):
            if os.path.exists(os.path.join(tmp, "port")):
                break
            time.sleep(0.05)
        with open(os.path.join(tmp, "server.log")) as f:
            server_metrics = int(re.search(r"metrics on port (\d+)", f.read()).group(1))
        with open(os.path.join(tmp, "port")) as f:
            grpc_port = int(f.read())
        web, web_metrics = start([os.path.join(BUILD, "client", "web", "emotion-web"), "--server",
                                  "127.0.0.1:%d" % grpc_port, "--listen", "127.0.0.1:0",
                                  "--metrics-listen", "127.0.0.1:0"],
                                 os.path.join(tmp, "web.log"), r"metrics on port (\d+)")
        for _ in range(100):
            with open(os.path.join(tmp, "web.log")) as f:
                if "portal is at" in f.read():
                    break
            time.sleep(0.05)
        try:
            # The portal's requests are counted by page: there is a family once one was answered.
            with open(os.path.join(tmp, "web.log")) as f:
                portal = re.search(r"portal is at (http://\S+/)", f.read()).group(1)
            urllib.request.urlopen(portal + "healthz", timeout=10).read()
            families = exported(server_metrics)
            families.update(exported(web_metrics))
        finally:
            web.terminate()
            web.wait(10)
    finally:
        server.terminate()
        server.wait(10)
    with open(os.path.join(tmp, "server.log")) as f:
        server_log = f.read()
    with open(os.path.join(tmp, "web.log")) as f:
        web_log = f.read()

# One line per event, the message first, then event= and the keys.
database = os.path.join(tmp, "emotion.db")
check(re.search(r"^emotion-server: listening on port %d, database %s event=listening port=%d "
                r"database=%s$" % (grpc_port, re.escape(database), grpc_port, re.escape(database)),
                server_log, re.M) is not None, "the server's listening line: " + server_log)
check(re.search(r"^emotion-server: metrics on port %d event=metrics_listening port=%d$" %
                (server_metrics, server_metrics), server_log, re.M) is not None,
      "the server's metrics line")
for event in ("stopping", "stopped"):
    check(re.search(r"^emotion-server: .* event=%s$" % event, server_log, re.M) is not None,
          "the server's %s line" % event)
check(re.search(r"^emotion-web: the portal is at http://127\.0\.0\.1:\d+/ \(session server "
                r"127\.0\.0\.1:%d\) event=listening port=\d+ server=127\.0\.0\.1:%d$" %
                (grpc_port, grpc_port), web_log, re.M) is not None, "the portal's listening line: " +
      web_log)
check(re.search(r"^emotion-web: .* event=stopping$", web_log, re.M) is not None,
      "the portal's stopping line")

check("emotion_live_sessions" in families and "emotion_web_requests_total" in families,
      "both programs export their families: %s" % sorted(families))

# The alert rules: well formed, each with a summary, every metric exported.
with open(os.path.join(MONITORING, "alerts.yml")) as f:
    rules = yaml.safe_load(f)
alerts = [r for g in rules["groups"] for r in g["rules"]]
check(len(alerts) >= 8, "alerts.yml has its rules (%d)" % len(alerts))
for rule in alerts:
    check(set(rule) >= {"alert", "expr", "labels", "annotations"}, "rule %s is whole" % rule)
    check(rule["labels"].get("severity") in ("page", "ticket"), "%s has a severity" % rule["alert"])
    check("summary" in rule["annotations"], "%s has a summary" % rule["alert"])
    check(rule["expr"].count("(") == rule["expr"].count(")"), "%s's brackets pair" % rule["alert"])
    for name in named(rule["expr"]):
        check(name in families, "alert %s names %s, which nothing exports" % (rule["alert"], name))
    check(bool(named(rule["expr"])) or "up{" in rule["expr"], "%s reads a metric" % rule["alert"])
# Each alert is explained for the operator.
with open(os.path.join(SOURCE, "docs", "operations.md")) as f:
    operations = f.read()
for rule in alerts:
    check("`%s`" % rule["alert"] in operations, "docs/operations.md explains %s" % rule["alert"])

# The dashboard: one panel per query at least, unique ids, every metric exported.
with open(os.path.join(MONITORING, "grafana", "dashboards", "emotion.json")) as f:
    dashboard = json.load(f)
ids = [p["id"] for p in dashboard["panels"]]
check(len(ids) == len(set(ids)) and len(ids) >= 10, "the dashboard's panels have unique ids")
for panel in dashboard["panels"]:
    for target in panel["targets"]:
        check(bool(named(target["expr"])), "panel %s reads a metric" % panel["title"])
        for name in named(target["expr"]):
            check(name in families, "panel %s names %s, which nothing exports" %
                  (panel["title"], name))
with open(os.path.join(MONITORING, "grafana", "provisioning", "datasources", "prometheus.yml")) as f:
    uid = yaml.safe_load(f)["datasources"][0]["uid"]
check(all(p["datasource"]["uid"] == uid for p in dashboard["panels"]),
      "the panels read the provisioned data source")

# The compose profiles: Prometheus and Grafana only with --profile monitoring, their files there,
# and Prometheus scraping the metrics ports the programs are given.
for layout, config in (("docker", "prometheus-clinic.yml"), ("group", "prometheus-group.yml")):
    folder = os.path.join(SOURCE, "deploy", layout)
    with open(os.path.join(folder, "compose.yaml")) as f:
        compose = yaml.safe_load(f)
    services = compose["services"]
    for name in ("prometheus", "grafana"):
        check(services.get(name, {}).get("profiles") == ["monitoring"],
              "%s: %s runs in the monitoring profile only" % (layout, name))
        for volume in services.get(name, {}).get("volumes", []):
            source = os.path.normpath(os.path.join(folder, volume.split(":")[0]))
            check(os.path.exists(source), "%s: %s mounts %s, which exists" % (layout, name, source))
    with open(os.path.join(MONITORING, config)) as f:
        prometheus = yaml.safe_load(f)
    check(prometheus["rule_files"] == ["/etc/prometheus/alerts.yml"], config + " loads the rules")
    listens = {}
    for name, service in services.items():
        command = service.get("command", [])
        if "--metrics-listen" in command:
            listens[name] = command[command.index("--metrics-listen") + 1].rsplit(":", 1)[1]
    targets = [t for job in prometheus["scrape_configs"] for s in job["static_configs"]
               for t in s["targets"]]
    check(len(targets) == len(listens), "%s scrapes every program that serves metrics" % config)
    for target in targets:
        host, port = target.rsplit(":", 1)
        check(listens.get(host) == port, "%s: %s is served there (%s)" % (config, target, listens))

if failures:
    sys.exit("%d checks failed" % len(failures))
print("monitoring: %d alerts, %d panels, %d families checked" %
      (len(alerts), len(dashboard["panels"]), len(families)))
