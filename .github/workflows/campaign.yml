# A campaign (or any scenario suite) over a CI matrix: one job builds the
# headless binary, four shards run slices of the (scenario, run) pairs with
# it, and the verdict job merges their reports into one JSON and JUnit file
# (`report merge` joins partial campaigns). Copy to your repository's
# .github/workflows/ and point SCENARIOS at your scenario files.
name: bto-sim campaign
on:
  workflow_dispatch:
  push:
    paths: ["scenarios/**", "assets/scenarios/**"]
env:
  SCENARIOS: assets/scenarios/
jobs:
  build:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@1.95.0
      - uses: Swatinem/rust-cache@v2
      - run: cargo build --release --locked --bin bto-sim
      - uses: actions/upload-artifact@v4
        with: { name: bto-sim, path: target/release/bto-sim }
  shards:
    needs: build
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false
      matrix: { shard: [1, 2, 3, 4] }
    steps:
      - uses: actions/checkout@v4
      - uses: actions/download-artifact@v4
        with: { name: bto-sim, path: bin }
      - run: chmod +x bin/bto-sim
      # Exit 1 (some scenario missed its [expect]) must not stop the report
      # from being uploaded: the verdict job decides.
      - run: bin/bto-sim headless "$SCENARIOS" --shard ${{ matrix.shard }}/4 --jobs 2 --report shard-${{ matrix.shard }}.json || test $? -eq 1
      - uses: actions/upload-artifact@v4
        with: { name: "shard-${{ matrix.shard }}", path: "shard-${{ matrix.shard }}.json" }
  verdict:
    needs: shards
    if: always()
    runs-on: ubuntu-latest
    steps:
      - uses: actions/download-artifact@v4
        with: { name: bto-sim, path: bin }
      - uses: actions/download-artifact@v4
        with: { pattern: "shard-*", path: shards }
      - run: chmod +x bin/bto-sim
      - run: bin/bto-sim report merge shards/*/shard-*.json --out all.json --junit all.xml
      - uses: actions/upload-artifact@v4
        if: always()
        with: { name: verdict, path: "all.*" }
