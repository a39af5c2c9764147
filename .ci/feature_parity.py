"""Fails when the extension build and `cargo test --workspace` would resolve different features.

Cargo unifies features per command. The extension (built by maturin: only ibsr-py's normal
dependencies) and the test build (every member, dev-dependencies included) must agree on the
features of every shared crate, or `make check` compiles rapier2d and its dependency tree twice.
When this fails, give ibsr-py's Cargo.toml the listed features (see the comment there).
"""

import re
import subprocess
import sys

LINE = re.compile(r"(\S+) (v\S+)(?: \(.*?\))? \[(.*)\]")


def features(*args: str) -> dict[tuple[str, str], str]:
    out = subprocess.run(
        ["cargo", "tree", "--prefix", "none", "-f", "{p} [{f}]", *args],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    found = {}
    for line in out.splitlines():
        m = LINE.match(line.replace(" (*)", "").replace(" (proc-macro)", ""))
        if m:
            found[(m[1], m[2])] = m[3]
    return found


def main() -> int:
    extension = features("-e", "normal,build", "-p", "ibsr-py")
    tests = features("--workspace", "-e", "normal,build,dev")
    differ = [
        f"  {name} {version}: extension [{extension[k]}] vs tests [{tests[k]}]"
        for k in sorted(extension)
        if k in tests and extension[k] != tests[k]
        for name, version in [k]
    ]
    if differ:
        print("feature sets differ between the extension and the test build:", *differ, sep="\n")
        return 1
    print(f"feature parity: {len(extension)} crates of the extension agree with the test build")
    return 0


if __name__ == "__main__":
    sys.exit(main())
