#!/usr/bin/env bash
# Installs galimo's systemd units on this machine (as root):
#
#   deploy/systemd/install.sh [--galimo PATH]
#
#   - PATH (e.g. build/galimo) copied to /usr/local/bin/galimo, which the units run (skipped without
#     --galimo: install it yourself, the same version on every machine);
#   - the system user and group `galimo` (no login, home /var/lib/galimo), if missing;
#   - /etc/galimo (root:galimo, 0750) with keys/ in it, and /etc/galimo/galimo.env from
#     galimo.env.example if there is none yet (never overwritten);
#   - galimo-coordinator.service and galimo-worker@.service in /etc/systemd/system.
# Nothing is enabled or started: edit /etc/galimo/galimo.env, make the keys, then
#   systemctl enable --now galimo-coordinator          # on the coordinator's machine
#   systemctl enable --now $(seq -f 'galimo-worker@%g' "$(nproc)")   # each worker machine: one per core
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
galimo=""
while (($#)); do
  case $1 in
    --galimo) galimo=${2:?--galimo needs a path}; shift 2 ;;
    -h|--help) sed -n '2,/^[^#]/{/^#/p}' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "install: unknown option $1" >&2; exit 2 ;;
  esac
done
[[ $(id -u) -eq 0 ]] || { echo "install: run as root" >&2; exit 1; }

if [[ -n "$galimo" ]]; then
  install -m 0755 "$galimo" /usr/local/bin/galimo
  echo "install: /usr/local/bin/galimo from $galimo"
fi
if ! getent passwd galimo >/dev/null; then
  useradd --system --user-group --home-dir /var/lib/galimo --no-create-home \
    --shell /usr/sbin/nologin --comment "galimo coordinator and workers" galimo
  echo "install: made the system user galimo"
fi
install -d -m 0750 -o root -g galimo /etc/galimo /etc/galimo/keys
if [[ ! -e /etc/galimo/galimo.env ]]; then
  install -m 0640 -o root -g galimo "$here/galimo.env.example" /etc/galimo/galimo.env
  echo "install: /etc/galimo/galimo.env (from galimo.env.example: edit it)"
fi
install -m 0644 "$here/galimo-coordinator.service" "$here/galimo-worker@.service" /etc/systemd/system/
if [[ -d /run/systemd/system ]]; then systemctl daemon-reload; fi
cat <<'EOF'
install: units in /etc/systemd/system. Next:
  edit /etc/galimo/galimo.env
  keys (as root): galimo keygen --name worker --out /etc/galimo/keys, and the coordinator's, admins'
    (README, "Running across machines"); then chown galimo: /etc/galimo/keys/*.key (mode 0600)
  systemctl enable --now galimo-coordinator     and/or     systemctl enable --now $(seq -f 'galimo-worker@%g' "$(nproc)")
EOF
