# Nightly regression run: the expert and shipped-MinD baselines re-run with the same seeds and compared
# (`harness nightly`: McNemar on flipped seeds, Holm across tasks, FPS within a tolerance).
# FPS in the committed baseline was measured on the machine that wrote it: on hosted runners the
# tolerance is wide; a self-hosted runner with its own baseline (`harness nightly --update`) can be
# strict.
name: nightly
on:
  schedule:
    - cron: "17 3 * * *"
  workflow_dispatch:
jobs:
  nightly:
    runs-on: ubuntu-latest
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v4
      - name: Mesa (software rendering)
        run: sudo apt-get update && sudo apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri mesa-vulkan-drivers
      - uses: dtolnay/rust-toolchain@1.95.0
      - name: Build
        run: cargo build --release --locked -p harness
      - name: Nightly comparison (expert)
        run: |
          target/release/harness nightly --suite all --baseline results/baselines/expert.json \
            --fps-tolerance 0.6 --out runs/nightly
      # On another CPU model MinD's renders differ in a few single pixels and burn's kernels now
      # and then change an action slightly (no flip measured; README, Hardening). McNemar flags
      # only a one-sided excess of pass->fail flips. The comparison ends with a `note:` when this
      # runner's CPU model or adapter differs from the one the baseline records (`made_on`).
      - name: Nightly comparison (shipped MinD tiny)
        if: always()
        run: |
          target/release/harness nightly --suite all --baseline results/baselines/mind-tiny.json \
            --fps-tolerance 0.6 --out runs/nightly-mind
      - name: Job summary
        if: always()
        run: |
          cat runs/nightly/comparison.md >> "$GITHUB_STEP_SUMMARY" || true
          cat runs/nightly-mind/comparison.md >> "$GITHUB_STEP_SUMMARY" || true
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: nightly
          path: |
            runs/nightly/episodes.csv
            runs/nightly/summary.json
            runs/nightly/comparison.json
            runs/nightly/comparison.md
            runs/nightly/bmf.json
            runs/nightly-mind/episodes.csv
            runs/nightly-mind/summary.json
            runs/nightly-mind/comparison.json
            runs/nightly-mind/comparison.md
            runs/nightly-mind/bmf.json
      # With a Bencher project (https://bencher.dev), track the BMF file:
      # - run: bencher run --adapter json --file runs/nightly/bmf.json --project mind-harness --branch main
