# The same checks as the project's own CI, on a stock GitHub-hosted Ubuntu runner: one script,
# .ci/run, called from both places. It installs lavapipe, the Vulkan loader, the validation
# layer and Xvfb, then runs fmt, clippy and `cargo test --locked` with CI set, so a missing
# Vulkan device fails the GPU tests instead of skipping them.
name: ci

on:
  push:
  pull_request:

jobs:
  test:
    runs-on: ubuntu-24.04
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
        with:
          components: rustfmt, clippy
      - uses: actions/setup-node@v4
        with:
          node-version: 20
      - uses: Swatinem/rust-cache@v2
      # .ci/run installs packages with apt-get, which needs root on the hosted runner.
      - name: .ci/run
        run: sudo --preserve-env=PATH,CARGO_HOME,RUSTUP_HOME,CI -E bash .ci/run
        env:
          CI: "true"
