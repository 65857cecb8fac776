#!/usr/bin/python3
"""The portal as a clinic runs it: HTTPS to the browser, gRPC over TLS to the server.

Makes trial certificates (deploy/clinic/make-trial-cert.sh), starts emotion-server with TLS and
emotion-web with --ca, --tls-cert and --tls-key, and signs in over HTTPS with Python's own TLS
client checking the certificate against the CA: the cookies are Secure, HSTS is sent, and the
pages come from the server over TLS. Also: without TLS, emotion-web refuses a non-loopback
address unless told --allow-remote, and a certificate without its key.

Usage: tls_test.py BUILD_DIR SOURCE_DIR
"""
import http.client
import os
import re
import ssl
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
from harness import check, finish, read_port  # noqa: E402
import urllib.parse

BUILD, SOURCE = sys.argv[1], sys.argv[2]
SERVER = os.path.join(BUILD, "server", "emotion-server")
WEB = os.path.join(BUILD, "client", "web", "emotion-web")
PASSWORD = "correct horse battery"






def main():
    tmp = tempfile.mkdtemp(prefix="emotion-tls-")
    procs = []
    try:
        tls = os.path.join(tmp, "tls")
        subprocess.run(["bash", os.path.join(SOURCE, "deploy", "clinic", "make-trial-cert.sh"), tls, "clinic.example"],
                       check=True, stdout=subprocess.DEVNULL)
        cert, key, ca = (os.path.join(tls, n) for n in ("server.crt", "server.key", "ca.crt"))

        refused = subprocess.run([WEB, "--listen", "0.0.0.0:0"], capture_output=True, text=True, timeout=20)
        check(refused.returncode == 2 and "not a loopback address" in refused.stderr,
              "plain HTTP on a non-loopback address is refused: " + refused.stderr.splitlines()[0])
        half = subprocess.run([WEB, "--tls-cert", cert], capture_output=True, text=True, timeout=20)
        check(half.returncode == 2 and "go together" in half.stderr, "a certificate without its key is refused")

        db = os.path.join(tmp, "emotion.db")
        subprocess.run([SERVER, "--create-admin", "admin", "--db", db, "--insecure-fast-password-hashing"],
                       input=PASSWORD + "\n", text=True, check=True, stdout=subprocess.DEVNULL)
        server = subprocess.Popen([SERVER, "--listen", "127.0.0.1:0", "--db", db, "--port-file",
                                   os.path.join(tmp, "sport"), "--tls-cert", cert, "--tls-key", key,
                                   "--insecure-fast-password-hashing"],
                                  stdout=open(os.path.join(tmp, "server.log"), "w"), stderr=subprocess.STDOUT)
        procs.append(server)
        sport = read_port(os.path.join(tmp, "sport"), server)
        web = subprocess.Popen([WEB, "--server", "localhost:%d" % sport, "--ca", ca, "--listen", "127.0.0.1:0",
                                "--port-file", os.path.join(tmp, "wport"), "--tls-cert", cert, "--tls-key", key],
                               stdout=open(os.path.join(tmp, "web.log"), "w"), stderr=subprocess.STDOUT)
        procs.append(web)
        wport = read_port(os.path.join(tmp, "wport"), web)

        context = ssl.create_default_context(cafile=ca)

        def request(method, path, body=None, cookies=None):
            c = http.client.HTTPSConnection("localhost", wport, context=context, timeout=30)
            headers = {}
            if body is not None:
                headers["Content-Type"] = "application/x-www-form-urlencoded"
            if cookies:
                headers["Cookie"] = "; ".join("%s=%s" % kv for kv in cookies.items())
            c.request(method, path, body=body, headers=headers)
            r = c.getresponse()
            data = r.read().decode()
            c.close()
            return r, data

        r, page = request("GET", "/login")
        check(r.status == 200, "the sign-in page over HTTPS, the certificate checked against the CA")
        check("max-age" in (r.getheader("Strict-Transport-Security") or ""), "HSTS is sent over HTTPS")
        login_cookie = r.getheader("Set-Cookie") or ""
        check("; Secure" in login_cookie, "the sign-in form's cookie is Secure")
        # Over TLS the cookies are __Host- ones: only this host may set them, so a sibling
        # subdomain cannot sign the browser in to an account of its choosing.
        check(login_cookie.startswith("__Host-emotion_login=") and "; Path=/" in login_cookie
              and "Domain" not in login_cookie, "the sign-in form's cookie carries the __Host- prefix")
        nonce = re.match(r"__Host-emotion_login=([0-9a-f]+)", login_cookie).group(1)
        csrf = re.search(r'name="csrf" value="([0-9a-f]+)"', page).group(1)
        form = urllib.parse.urlencode({"csrf": csrf, "name": "admin", "password": PASSWORD})
        r, _ = request("POST", "/login", form, {"__Host-emotion_login": nonce})
        token_cookie = [v for k, v in r.getheaders() if k.lower() == "set-cookie" and v.startswith("__Host-emotion_token=")]
        check(r.status == 303 and token_cookie and "; Secure" in token_cookie[0] and "HttpOnly" in token_cookie[0],
              "signed in: the token's cookie is Secure and HttpOnly")
        token = re.match(r"__Host-emotion_token=([A-Za-z0-9_-]+)", token_cookie[0]).group(1) if token_cookie else ""
        r, page = request("GET", "/admin", cookies={"__Host-emotion_token": token})
        check(r.status == 200 and "Administration" in page, "the admin page, made from the server over gRPC with TLS")
        r, _ = request("GET", "/admin", cookies={"emotion_token": token})
        check(r.status == 303, "the token under the plain name (as a sibling could set it) is not read over TLS")

        try:
            bad = ssl.create_default_context()  # the system's CAs, which do not know the trial CA
            c = http.client.HTTPSConnection("localhost", wport, context=bad, timeout=10)
            c.request("GET", "/login")
            c.getresponse()
            check(False, "a client that does not trust the clinic's CA is refused")
        except ssl.SSLError:
            check(True, "a client that does not trust the clinic's CA is refused")
    except Exception as e:
        check(False, "the test ran through: %r" % e)
    finally:
        return finish(procs, tmp)


if __name__ == "__main__":
    sys.exit(main())
