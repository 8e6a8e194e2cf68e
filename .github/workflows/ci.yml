# The README's test command on Ubuntu's current LTS and the one before it: two Mesa releases, two
# Pythons. .ci/run (= make test) is the same entry as on a developer's machine.
name: ci

on:
  push:
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

concurrency:
  group: ci-${{ github.ref }}
  cancel-in-progress: true

jobs:
  test:
    strategy:
      fail-fast: false
      matrix:
        include:
          - os: ubuntu-24.04
            python: "3.12"
          - os: ubuntu-22.04     # its python3 is 3.10; tomllib needs 3.11
            python: "3.11"
    runs-on: ${{ matrix.os }}
    timeout-minutes: 30
    steps:
      - uses: actions/checkout@v4

      - uses: actions/setup-python@v5
        with:
          python-version: ${{ matrix.python }}

      # The Makefile's own list (Mesa EGL/DRI, OSMesa, Xvfb); the runner user is not root, so this
      # one target runs under sudo and `make test` below finds everything installed.
      - name: Debian packages
        run: sudo make sysdeps

      - name: Mesa version
        run: dpkg-query -W libgl1-mesa-dri libegl-mesa0 libosmesa6 || true

      - name: make test
        run: .ci/run
        env:
          PYTHON: python   # setup-python's interpreter, for the Makefile's venv

      # Golden failures leave actual/expected/diff PNGs and an HTML page per scene in
      # test-results/golden/ (index.html lists them; golden-sse4.1/ holds the no-AVX rerun's).
      - name: Upload the golden report
        if: failure()
        uses: actions/upload-artifact@v4
        with:
          name: golden-report-${{ matrix.os }}
          path: test-results/
          if-no-files-found: ignore
          retention-days: 14
