#!/usr/bin/env bash
# Counts vkskin's public API, per top-level module, from rustdoc's own index of it:
#
# - items: the entries of `target/doc/vkskin/all.html` (structs, enums, functions, constants,
#   traits, type aliases, macros, statics: everything rustdoc lists), by the module they sit in;
# - methods: the inherent methods and associated constants on the documented types (each
#   type's page, its "Implementations" section: trait impls such as `Clone` are not counted);
# - undocumented: public items without a doc comment (rustdoc's `missing_docs` lint), by the
#   file's module.
#
# Usage: [API_COUNT_LIST=1] scripts/api_count.sh [FEATURES]   (default: gpu,heat, what an engine builds with;
# `default,testing` for everything). API_COUNT_LIST=1 lists the undocumented items too. Builds the docs without the default features, so `bench`
# and `testing` count only when named. Needs python3. The issue's goal (issue 17): at most 60
# items outside `cli` that an engine uses, each documented.
set -euo pipefail
cd "$(dirname "$0")/.."
features="${1:-gpu,heat}"
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
# `-W missing_docs`: rustdoc runs the lint too, so one doc build gives both counts. Own folder
# (`target/api-count`): its flags would otherwise make the next `cargo doc` rebuild.
RUSTDOCFLAGS="-W missing_docs" cargo doc --release --no-deps --lib --no-default-features \
    --features "$features" --target-dir target/api-count >"$log" 2>&1 || {
    cat "$log" >&2
    exit 1
}
python3 - target/api-count/doc/vkskin "$log" "$features" <<'EOF'
import collections, html, os, re, sys

doc, log, features = sys.argv[1], sys.argv[2], sys.argv[3]
text = open(os.path.join(doc, "all.html"), encoding="utf-8").read()
items = collections.Counter()
methods = collections.Counter()
for href, name in re.findall(r'<li><a href="([^"]+)">([^<]+)</a></li>', text):
    name = html.unescape(name)
    module = name.split("::")[0] if "::" in name else "(crate root)"
    items[module] += 1
    # The type's own page: count the inherent methods and associated constants.
    page = os.path.join(doc, href)
    if re.search(r"/(struct|enum|union|trait)\.", "/" + href) and os.path.exists(page):
        body = open(page, encoding="utf-8").read()
        start = body.find('id="implementations-list"')
        if start < 0:
            start = body.find('id="required-methods"')
        if start >= 0:
            end = body.find('id="trait-implementations"', start)
            part = body[start : end if end > 0 else len(body)]
            methods[module] += len(set(re.findall(r'id="((?:ty)?method\.[^"]+|associatedconstant\.[^"]+)"', part)))

undocumented = collections.Counter()
for m in re.finditer(r"missing documentation for [^\n]*\n\s*--> src/([A-Za-z_]+)", open(log).read()):
    first = m.group(1)
    undocumented["(crate root)" if first in ("lib",) else first] += 1

modules = sorted(set(items) | set(undocumented), key=lambda m: (-items[m], m))
print(f"vkskin public API (features: {features})")
print(f"{'module':<14} {'items':>6} {'methods':>8} {'undocumented':>13}")
for m in modules:
    print(f"{m:<14} {items[m]:>6} {methods[m]:>8} {undocumented[m]:>13}")
if os.environ.get("API_COUNT_LIST"):
    for m in re.finditer(r"missing documentation for ([^\n]*)\n\s*--> (src/[^\n]*)", open(log).read()):
        print(f"undocumented: {m.group(2)}: {m.group(1)}")
print(f"{'total':<14} {sum(items.values()):>6} {sum(methods.values()):>8} {sum(undocumented.values()):>13}")
EOF
