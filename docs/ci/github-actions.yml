# Image regression for a repository that keeps bumpmap scenes and their golden PNGs:
# copy this file to .github/workflows/image-regression.yml and set BUMPMAP_GIT and
# BUMPMAP_REF below. The suite here is the folder `goldens/` (NAME.toml scenes, each
# with its NAME.png beside it, and an optional regress.toml of tolerances).
#
# It runs in a Debian 12 container on a hosted Linux runner, so the renders come from
# the same lavapipe (Mesa's CPU Vulkan driver, from Debian's packages) as goldens
# made with `bumpmap regress goldens --update missing` on a Debian 12 machine; each
# golden records the device and driver that made it, and a failure says when they
# differ from the runner's.
#
# The job fails (exit status 1) when a render is beyond its tolerance or a golden
# is missing, and 2 on an error (a bad scene or tolerance, a corrupt golden, no
# driver). CI is set on every runner, and bumpmap never writes goldens then (nor
# anywhere) without an explicit --update: a new scene fails until its golden is
# committed. To accept a render, download the artifact and commit
# regress-out/NAME-actual.png as goldens/NAME.png: it is exactly the golden that
# `--update` would write.
name: image regression

on:
  push:
  pull_request:

permissions:
  contents: read
  checks: write # for the JUnit test report

env:
  BUMPMAP_GIT: https://github.com/OWNER/bumpmap.git # where you get bumpmap from
  BUMPMAP_REF: main # a tag or commit, so that every run renders with the same code

jobs:
  regress:
    runs-on: ubuntu-latest
    container: debian:12
    steps:
      - name: Install lavapipe, the Vulkan loader and bumpmap's build dependencies
        run: |
          apt-get update -q
          DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
            mesa-vulkan-drivers libvulkan1 libvulkan-dev \
            libshaderc-dev glslang-dev spirv-tools gcc g++ git curl ca-certificates

      - uses: actions/checkout@v4
        with:
          path: project
          # lfs: true   # if the goldens are in Git LFS (a pointer is reported as such)

      - name: Install Rust (bumpmap needs 1.88 or newer; Debian 12's rustc is older)
        run: |
          curl -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal
          echo "$HOME/.cargo/bin" >> "$GITHUB_PATH"

      - uses: actions/cache@v4
        with:
          path: |
            ~/.cargo/registry
            bumpmap/target
          key: bumpmap-${{ env.BUMPMAP_REF }}-debian12

      - name: Build bumpmap
        # Built inside its own checkout, so that its .cargo/config.toml (which links
        # Debian 12's static shaderc libraries) applies.
        run: |
          git init -q bumpmap
          cd bumpmap
          git fetch -q --depth 1 "$BUMPMAP_GIT" "$BUMPMAP_REF"
          git checkout -q FETCH_HEAD
          cargo build --release --locked
          echo "$PWD/target/release" >> "$GITHUB_PATH"

      - name: Check the renders against the goldens
        working-directory: project
        run: bumpmap regress goldens --junit regress-out/junit.xml --report regress-out/report

      - name: Upload the artifacts (failures' actual/expected/diff PNGs, summary, report)
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: image-regression
          path: project/regress-out/
          if-no-files-found: ignore

      - name: Show the JUnit results
        if: always()
        uses: mikepenz/action-junit-report@v5
        with:
          report_paths: project/regress-out/junit.xml
          check_name: image regression
