#!/usr/bin/env bash
# The Debian programs some tests use: chromium (the results page and the MLflow UI in a browser) and
# postgresql (the tracking server, ddtp.tracking_server).  `make test` calls this: where one is missing
# and this runs as root with apt-get, it is installed (about 45 s for chromium); otherwise the tests
# that need it are skipped, and this says so.  Never fails the build.
missing=()
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
{ command -v initdb >/dev/null 2>&1 || ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; } || missing+=(postgresql)
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  echo "system_deps: installing ${missing[*]} (Debian packages, for the browser and tracking-server tests)"
  apt-get install -y -q "${missing[@]}" >/tmp/ddtp-apt.log 2>&1 ||
    { apt-get update -q >>/tmp/ddtp-apt.log 2>&1 && apt-get install -y -q "${missing[@]}" >>/tmp/ddtp-apt.log 2>&1; } ||
    echo "system_deps: apt-get failed (log: /tmp/ddtp-apt.log); the tests that need ${missing[*]} will be skipped"
else
  echo "system_deps: ${missing[*]} not installed (Debian: sudo apt install ${missing[*]}); the tests that need them will be skipped"
fi
exit 0
