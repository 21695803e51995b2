#!/usr/bin/env bash
# Unpack MathJax 3 (npm package `mathjax`, es5 bundle + fonts) into $1 so that the book renders
# maths with no network.  The tarball is fetched once with `npm pack` (integrity checked by npm)
# into a cache outside the repository; later runs (and `make clean`) need no network.
# Without npm or registry access, a loader for the CDN copy is written instead and the status
# page says so.
set -euo pipefail
dest=${1:?usage: tools/mathjax.sh DEST_DIR}
version=${MATHJAX_VERSION:-3.2.2}
cache=${MATHJAX_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/repswitch}
tgz="$cache/mathjax-$version.tgz"
mkdir -p "$dest" "$cache"
if [ ! -s "$tgz" ] && command -v npm >/dev/null 2>&1; then
    (cd "$cache" && npm pack "mathjax@$version" --silent >/dev/null 2>&1) || rm -f "$tgz"
fi
if [ -s "$tgz" ]; then
    tar xzf "$tgz" -C "$dest" --strip-components=2 package/es5
    sha=$(sha256sum "$tgz" | cut -d' ' -f1)
    printf 'MathJax %s is served locally from the book (`_static/mathjax/`, npm package `mathjax@%s`, es5 bundle, tarball sha256 `%s`): equations render with no network.\n' \
        "$version" "$version" "$sha" > "$dest/SOURCE"
else
    printf '%s\n' "document.write('<script src=\"https://cdn.jsdelivr.net/npm/mathjax@$version/es5/tex-chtml.js\"><\/script>');" > "$dest/tex-chtml.js"
    printf 'npm or the npm registry was not reachable when the book was built: `_static/mathjax/tex-chtml.js` loads MathJax %s from the jsDelivr CDN, so equations need a network to render (run `make mathjax` with npm available to serve it locally).\n' \
        "$version" > "$dest/SOURCE"
fi
echo "mathjax: $(cat "$dest/SOURCE")"
