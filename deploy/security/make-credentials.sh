#!/usr/bin/env bash
# make-credentials.sh [--days N] [--rights FILE] [--force] [DIR]
#
# Makes the DDS Security credentials of an rfdi system into DIR (default: security/ in the build
# directory; never commit what it makes): one CA, used as both the identity CA and the
# permissions CA; an identity (EC P-256 key and certificate, subject CN=NAME,O=rfdi) and a signed
# permissions file for every name in rights.txt (--rights FILE for another table); and the
# governance (governance.xml of this directory), signed. `rfdi run --secure DIR` and the console's
# `--secure DIR` read them:
#
#   DIR/identity_ca.pem, DIR/permissions_ca.pem   the CA's certificate (the same CA twice)
#   DIR/governance.p7s                            the governance, S/MIME-signed by the CA
#   DIR/NAME/cert.pem, DIR/NAME/key.pem           the identity (the key readable by its owner only)
#   DIR/NAME/permissions.p7s                      its permissions, S/MIME-signed by the CA
#   DIR/ca/ca.key                                 the CA's private key: keep it off the hosts that
#                                                 only run rfdi (they need everything but DIR/ca)
#
# Certificates and grants are valid from now for N days (--days, 365). An existing DIR with
# credentials in it is refused unless --force (which makes everything again, a new CA included).
# Exit status: 0 made, 2 bad input (flag, rights table), 1 openssl failed.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"

usage() { sed -n '2,2s/^# //p' "${BASH_SOURCE[0]}" >&2; exit 2; }
die() { echo "make-credentials.sh: $*" >&2; exit 2; }

days=365 rights="$HERE/rights.txt" force=0 dir=""
while (($#)); do
  case "$1" in
    --days) [[ $# -ge 2 && "$2" =~ ^[1-9][0-9]{0,4}$ ]] || die "--days: expected a whole number of days, 1 to 99999"
            days="$2"; shift 2 ;;
    --rights) [[ $# -ge 2 ]] || usage; rights="$2"; shift 2 ;;
    --force) force=1; shift ;;
    -h|--help) usage ;;
    -*) die "unknown flag $1" ;;
    *) [[ -z "$dir" ]] || die "one directory, not '$dir' and '$1'"; dir="$1"; shift ;;
  esac
done
dir="${dir:-${RFDI_BUILD_DIR:-$ROOT/build}/security}"
command -v openssl >/dev/null || die "openssl not found (Debian package openssl)"
[[ -r "$rights" ]] || die "$rights: cannot read the rights table"
[[ -r "$HERE/governance.xml" && -r "$HERE/permissions.xml.in" ]] ||
  die "governance.xml and permissions.xml.in missing from $HERE"

# The rights table: NAME publish|subscribe TOPIC...; names as the services call themselves.
declare -A publish subscribe
names=()
lineno=0
while read -r name kind topics || [[ -n "$name" ]]; do
  lineno=$((lineno + 1))
  [[ -z "$name" || "$name" == \#* ]] && continue
  [[ "$name" =~ ^[a-z0-9_-]{1,64}$ ]] ||
    die "$rights:$lineno: identity '$name': expected 1 to 64 of a-z 0-9 _ -"
  [[ -n "$topics" ]] || die "$rights:$lineno: $name $kind: no topic"
  for t in $topics; do
    [[ "$t" =~ ^[A-Za-z0-9_/*?.-]+$ ]] || die "$rights:$lineno: topic '$t': unexpected characters"
  done
  case "$kind" in
    publish) publish[$name]="${publish[$name]:-} $topics" ;;
    subscribe) subscribe[$name]="${subscribe[$name]:-} $topics" ;;
    *) die "$rights:$lineno: '$kind': expected publish or subscribe" ;;
  esac
  [[ " ${names[*]} " == *" $name "* ]] || names+=("$name")
done < "$rights"
((${#names[@]})) || die "$rights: no identity"

if [[ -e "$dir/ca/ca.key" || -e "$dir/governance.p7s" ]] && ((force == 0)); then
  die "$dir already holds credentials: pass --force to make new ones (a new CA: every identity changes)"
fi
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
rm -rf "$dir/ca" "$dir/identity_ca.pem" "$dir/permissions_ca.pem" "$dir/governance.p7s"
for n in "${names[@]}"; do rm -rf "${dir:?}/$n"; done
umask 077
mkdir -p "$dir/ca"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

ssl() { openssl "$@" 2>"$tmp/err" || { cat "$tmp/err" >&2; echo "make-credentials.sh: openssl $1 failed" >&2; exit 1; }; }
new_key() { ssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1"; }
serial() { echo "0x$(openssl rand -hex 8)"; }
smime_sign() {  # IN OUT: S/MIME (text), as Fast DDS's Access-Permissions plugin verifies it
  ssl smime -sign -in "$1" -text -out "$2" -signer "$dir/ca/ca.pem" -inkey "$dir/ca/ca.key"
}

# The CA (identity and permissions CA in one).
new_key "$dir/ca/ca.key"
ssl req -x509 -new -key "$dir/ca/ca.key" -sha256 -days "$days" -set_serial "$(serial)" \
  -subj "/O=rfdi/CN=rfdi CA" -addext "basicConstraints=critical,CA:TRUE" \
  -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" -out "$dir/ca/ca.pem"
umask 022
install -m 644 "$dir/ca/ca.pem" "$dir/identity_ca.pem"
install -m 644 "$dir/ca/ca.pem" "$dir/permissions_ca.pem"
cp "$HERE/governance.xml" "$dir/governance.xml"
smime_sign "$dir/governance.xml" "$dir/governance.p7s"

# The grants' validity: the certificates' (UTC, as the plugin reads it).
not_before="$(date -u +%Y-%m-%dT%H:%M:%S)"
not_after="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)"
printf 'basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n' > "$tmp/ext"

topics_xml() {  # KIND TOPICS...: <publish> or <subscribe> with one <topic> each
  local kind="$1"; shift
  echo "        <$kind>"
  echo "          <topics>"
  for t in "$@"; do echo "            <topic>$t</topic>"; done
  echo "          </topics>"
  echo "        </$kind>"
}

for n in "${names[@]}"; do
  mkdir -p "$dir/$n"
  umask 077
  new_key "$dir/$n/key.pem"
  umask 022
  ssl req -new -key "$dir/$n/key.pem" -subj "/O=rfdi/CN=$n" -out "$tmp/$n.csr"
  ssl x509 -req -in "$tmp/$n.csr" -CA "$dir/ca/ca.pem" -CAkey "$dir/ca/ca.key" -set_serial "$(serial)" \
    -sha256 -days "$days" -extfile "$tmp/ext" -out "$dir/$n/cert.pem"
  rules=""
  # shellcheck disable=SC2086  # the topic lists split on blanks
  [[ -n "${publish[$n]:-}" ]] && rules+="$(topics_xml publish ${publish[$n]})"$'\n'
  # shellcheck disable=SC2086
  [[ -n "${subscribe[$n]:-}" ]] && rules+="$(topics_xml subscribe ${subscribe[$n]})"$'\n'
  rules="${rules%$'\n'}"
  NAME="$n" SUBJECT="CN=$n,O=rfdi" NB="$not_before" NA="$not_after" RULES="$rules" awk '
    { gsub(/@NAME@/, ENVIRON["NAME"]); gsub(/@SUBJECT@/, ENVIRON["SUBJECT"])
      gsub(/@NOT_BEFORE@/, ENVIRON["NB"]); gsub(/@NOT_AFTER@/, ENVIRON["NA"]) }
    /^@RULES@$/ { print ENVIRON["RULES"]; next }
    { print }' "$HERE/permissions.xml.in" > "$dir/$n/permissions.xml"
  smime_sign "$dir/$n/permissions.xml" "$dir/$n/permissions.p7s"
done
echo "credentials for ${names[*]} in $dir (CA key: $dir/ca/ca.key)"
