#!/usr/bin/env bash
# On a machine with an NVIDIA GPU: the CUDA tests, then the CNN benchmark on the GPU, in one go.
#     bash bench/device_check.sh        (creates .venv with `make` if needed)
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || make .venv/.installed TORCH="${TORCH:-torch}"
.venv/bin/python -c "import torch, sys; sys.exit(0 if torch.cuda.is_available() else 'no CUDA device visible to torch')"
.venv/bin/python -m pytest -q tests/test_cuda.py tests/test_policy.py
.venv/bin/python bench/bench_cnn.py --device cuda
