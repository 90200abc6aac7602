# The README's test command on every push and pull request, on a fresh Debian 12
# with Python 3.11 (the machine the project is built for): the command does its
# own set-up (virtual environment, the locked packages, OSMesa, Chromium).
name: test
on:
  push:
  pull_request:
  workflow_dispatch:
permissions:
  contents: read
jobs:
  test:
    runs-on: ubuntu-latest
    container: debian:12
    timeout-minutes: 90
    steps:
      - name: git, for the checkout and the test command's view of stored outputs
        run: apt-get update -qq && apt-get install -y -qq --no-install-recommends git ca-certificates
      - uses: actions/checkout@v4
      - name: trust the checkout (the container's user differs from its owner)
        run: git config --global --add safe.directory "$GITHUB_WORKSPACE"
      - name: bash scripts/test.sh
        run: bash scripts/test.sh
      - name: keep the screenshots and the nbval reports
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: test-reports
          path: |
            _build/screenshots
            _build/*.xml
          if-no-files-found: ignore
