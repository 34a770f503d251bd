#!/usr/bin/env bash
# A throwaway PostgreSQL cluster for the tests: `pg-cluster.sh start DIR` creates and starts
# one in DIR (a new directory) on a free port of 127.0.0.1, and prints its URL;
# `pg-cluster.sh stop DIR` stops it, `pg-cluster.sh resume DIR` starts it again on its port. As root, the cluster runs as the `postgres` user
# (PostgreSQL refuses to run as root). Needs Debian's `postgresql` package (or the server's
# binaries on PATH).
set -euo pipefail

command="${1:?usage: pg-cluster.sh start|stop|resume DIR}"
dir="${2:?usage: pg-cluster.sh start|stop DIR}"

# Debian keeps the server's programs out of PATH.
if ! command -v pg_ctl >/dev/null 2>&1; then
  for bin in /usr/lib/postgresql/*/bin; do
    [[ -x "$bin/pg_ctl" ]] && PATH="$bin:$PATH"
  done
fi
command -v pg_ctl >/dev/null 2>&1 || { echo "pg-cluster.sh: no pg_ctl (apt-get install postgresql)" >&2; exit 1; }

as_owner() {
  if [[ "$(id -u)" == 0 ]]; then
    runuser -u postgres -- "$@"
  else
    "$@"
  fi
}

start_server() {
  # Durability is not under test here: fsync off keeps the suite quick on a busy disk.
  local options="-p $1 -k $dir -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=300"
  # With PG_CLUSTER_TLS=1 the cluster also takes TLS, with a self-signed certificate for
  # 127.0.0.1 (DIR/server.crt, which a client names as its sslrootcert).
  if [[ "${PG_CLUSTER_TLS:-0}" == 1 || -f "$dir/server.crt" ]]; then
    options="$options -c ssl=on -c ssl_cert_file=$dir/server.crt -c ssl_key_file=$dir/server.key"
  fi
  as_owner pg_ctl -D "$dir/data" -l "$dir/server.log" -w -t 60 -o "$options" \
    start >/dev/null || { cat "$dir/server.log" >&2; exit 1; }
}

make_certificate() {
  openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj "/CN=127.0.0.1" \
    -addext "subjectAltName=IP:127.0.0.1" -addext "basicConstraints=critical,CA:FALSE" \
    -addext "extendedKeyUsage=serverAuth" \
    -keyout "$dir/server.key" -out "$dir/server.crt" >"$dir/openssl.log" 2>&1 \
    || { cat "$dir/openssl.log" >&2; exit 1; }
  chmod 600 "$dir/server.key"
  chmod 644 "$dir/server.crt"
  [[ "$(id -u)" == 0 ]] && chown postgres "$dir/server.key" "$dir/server.crt"
  return 0
}

case "$command" in
  start)
    port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
    mkdir -p "$dir"
    [[ "$(id -u)" == 0 ]] && chown postgres "$dir"
    as_owner initdb -D "$dir/data" -U gaswarm --auth=trust -E UTF8 --locale=C >"$dir/initdb.log" 2>&1 \
      || { cat "$dir/initdb.log" >&2; exit 1; }
    echo "$port" >"$dir/port"
    [[ "${PG_CLUSTER_TLS:-0}" == 1 ]] && make_certificate
    start_server "$port"
    echo "postgres://gaswarm@127.0.0.1:$port/postgres"
    ;;
  resume)
    start_server "$(cat "$dir/port")"
    ;;
  stop)
    as_owner pg_ctl -D "$dir/data" -m fast -w stop >/dev/null
    ;;
  *)
    echo "usage: pg-cluster.sh start|stop|resume DIR" >&2
    exit 2
    ;;
esac
