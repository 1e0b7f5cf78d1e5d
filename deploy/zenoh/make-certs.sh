#!/bin/sh
# Lab CA + one certificate per identity for deploy/zenoh (mutual TLS; ECDSA P-256, X.509 v3).
# Usage: deploy/zenoh/make-certs.sh [OUT_DIR] [ROUTER_HOSTNAME...]   (default: deploy/zenoh/tls zenoh zenoh-router)
# The router certificate names every hostname clients use to reach it (verify_name_on_connect).
# Each client certificate's common name is its identity in router.json5's access_control:
#   pushlab-sim, pushlab-controller, pushlab-operator (control verbs), pushlab-viewer (read only),
#   pushlab-recorder, pushlab-classifier.
# The private keys stay where they are written (mode 600): never commit them.
set -eu
OUT=${1:-$(dirname "$0")/tls}
shift 2>/dev/null || true
NAMES=${*:-"zenoh zenoh-router"}
IDENTITIES="sim controller operator viewer recorder classifier"
mkdir -p "$OUT"
cd "$OUT"
umask 077
key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }
key ca-key.pem
openssl req -x509 -new -key ca-key.pem -days 825 -subj "/CN=pushlab-lab-ca" -out ca.pem \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign"
sign() { # name cn usage [san]
  key "$1-key.pem"
  openssl req -new -key "$1-key.pem" -subj "/CN=$2" -out "$1.csr"
  printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=%s\n' "$3" > "$1.ext"
  if [ -n "${4:-}" ]; then printf 'subjectAltName=%s\n' "$4" >> "$1.ext"; fi
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days 825 -out "$1.pem" \
    -extfile "$1.ext" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}
SAN=$(for n in $NAMES; do printf 'DNS:%s,' "$n"; done | sed 's/,$//')
sign router pushlab-router serverAuth "$SAN"
for id in $IDENTITIES; do sign "$id" "pushlab-$id" clientAuth; done
chmod 644 ./*.pem
chmod 600 ./*-key.pem
rm -f ca.srl
echo "wrote $(pwd): ca.pem router.pem $(for id in $IDENTITIES; do printf '%s.pem ' "$id"; done)(+ keys)"
