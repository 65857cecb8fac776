#!/usr/bin/env bash
# Makes a self-signed CA and a server certificate for a trial: not for production (use a
# certificate from your organisation's CA instead; docs/operations.md).
# Usage: deploy/clinic/make-trial-cert.sh OUT_DIR HOSTNAME [IP]
# Writes OUT_DIR/ca.crt (give it to clients: emotionctl --ca, emotion-agent --ca), server.crt,
# server.key (mode 0600).
set -euo pipefail
out=${1:?usage: make-trial-cert.sh OUT_DIR HOSTNAME [IP]}
host=${2:?usage: make-trial-cert.sh OUT_DIR HOSTNAME [IP]}
ip=${3:-127.0.0.1}
mkdir -p "$out"
umask 077
openssl req -x509 -newkey rsa:3072 -nodes -days 365 -subj "/CN=E-Motion trial CA" \
  -keyout "$out/ca.key" -out "$out/ca.crt" 2>/dev/null
openssl req -newkey rsa:3072 -nodes -subj "/CN=$host" \
  -keyout "$out/server.key" -out "$out/server.csr" 2>/dev/null
printf 'subjectAltName=DNS:%s,DNS:localhost,IP:%s,IP:127.0.0.1\nextendedKeyUsage=serverAuth\n' \
  "$host" "$ip" > "$out/server.ext"
openssl x509 -req -in "$out/server.csr" -CA "$out/ca.crt" -CAkey "$out/ca.key" -CAcreateserial \
  -days 365 -extfile "$out/server.ext" -out "$out/server.crt" 2>/dev/null
rm -f "$out/server.csr" "$out/server.ext" "$out/ca.srl"
chmod 0644 "$out/ca.crt" "$out/server.crt"
echo "wrote $out/ca.crt, $out/server.crt, $out/server.key"
