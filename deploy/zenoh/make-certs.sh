#!/bin/sh
# Lab CA + router / service / viewer certificates for deploy/zenoh (mutual TLS).
# Usage: deploy/zenoh/make-certs.sh [OUT_DIR] [ROUTER_HOSTNAME...]   (default: deploy/zenoh/tls zenoh zenoh-router)
# The router certificate names every hostname clients use to reach it (verify_name_on_connect).
set -eu
BITS=${BITS:-3072}
OUT=${1:-$(dirname "$0")/tls}
shift 2>/dev/null || true
NAMES=${*:-"zenoh zenoh-router"}
mkdir -p "$OUT"
cd "$OUT"
openssl req -x509 -newkey "rsa:$BITS" -nodes -days 825 -subj "/CN=pushlab-lab-ca" -keyout ca-key.pem -out ca.pem
sign() { # name cn usage [san]   (X.509 v3: rustls rejects v1 certificates)
  openssl req -newkey "rsa:$BITS" -nodes -subj "/CN=$2" -keyout "$1-key.pem" -out "$1.csr"
  printf 'basicConstraints=CA:FALSE\nkeyUsage=digitalSignature,keyEncipherment\nextendedKeyUsage=%s\n' "$3" > "$1.ext"
  if [ -n "${4:-}" ]; then printf 'subjectAltName=%s\n' "$4" >> "$1.ext"; fi
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days 825 -out "$1.pem" -extfile "$1.ext"
  rm -f "$1.csr" "$1.ext"
}
SAN=$(for n in $NAMES; do printf 'DNS:%s,' "$n"; done | sed 's/,$//')
sign router pushlab-router serverAuth,clientAuth "$SAN"
sign service pushlab-service clientAuth
sign viewer pushlab-viewer clientAuth
chmod 600 ./*-key.pem
echo "wrote $(pwd): ca.pem router.pem service.pem viewer.pem (+ keys)"
