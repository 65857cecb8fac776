"""What the portal's Python tests share: a checklist that reports each check and collects the
failures, and waiting for a program's port file."""
import os
import shutil
import subprocess
import time

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def read_port(path, proc, timeout=20):
    """The port a program wrote to `path` (--port-file); fails when it exits or takes too long."""
    end = time.time() + timeout
    while time.time() < end:
        if os.path.exists(path) and open(path).read().strip():
            return int(open(path).read())
        if proc.poll() is not None:
            raise RuntimeError("%s exited with %d" % (proc.args[0], proc.returncode))
        time.sleep(0.05)
    raise RuntimeError("%s did not write %s" % (proc.args[0], path))


def finish(procs, tmp):
    """Stops the programs (SIGTERM, then SIGKILL after 10 s); on failure prints the end of each
    log in `tmp`; removes `tmp`. Returns the exit code: 1 when a check failed."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
    if failures:
        for log in sorted(os.listdir(tmp)):
            if log.endswith(".log"):
                print("---- " + log)
                print(open(os.path.join(tmp, log)).read()[-3000:])
    shutil.rmtree(tmp, ignore_errors=True)
    print("%d failed" % len(failures) if failures else "all passed")
    return 1 if failures else 0
