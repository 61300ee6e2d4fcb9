#!/usr/bin/env bash
# TD2GN eager / compiled / CUDA-graph-captured against SB3 TD3 and SAC on the same GPU, in one run (steps/s).
# Under 5 minutes on one H100-class GPU. Output: markdown on stdout (commit it as benchmarks/results/gpu_check.md).
#
#   bash benchmarks/measure/gpu_check.sh --fetch-wheels   # here, with PyPI: the pure-Python packages a bare GPU image lacks,
#                                                 # into .whl/ (git-ignored), for Python 3.12
#   bash benchmarks/measure/gpu_check.sh                  # on the GPU machine (Python with a CUDA build of torch), repo root
#
# The GPU machine needs torch with CUDA and numpy/pandas/matplotlib (a PyTorch image has them); stable-baselines3,
# gymnasium (and mujoco, for HalfCheetah-v4 instead of Pendulum-v1) come from .whl/ when they are not installed.
set -euo pipefail
cd "$(dirname "$0")/.."

if [[ "${1:-}" == "--fetch-wheels" ]]; then
    python3 -m pip download --quiet --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
        --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 -d .whl \
        stable-baselines3==2.9.2 gymnasium==1.4.0 farama-notifications==0.0.6 cloudpickle==3.1.3 \
        mujoco==3.11.0 glfw==2.10.0 pyopengl==3.1.10
    ls .whl
    exit 0
fi

python3 -c "import sys, torch; sys.exit(0 if torch.cuda.is_available() else f'No CUDA device here (torch {torch.__version__}, \
torch.cuda.is_available() is False): run this on a machine with an NVIDIA GPU and a CUDA build of torch.')"
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
if compgen -G ".whl/*.whl" >/dev/null; then
    python3 -m pip install --quiet --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/sb3_stabq_site .whl/*.whl
    export PYTHONPATH="$PYTHONPATH:/tmp/sb3_stabq_site"
fi
export MUJOCO_GL=egl PYTHONUNBUFFERED=1 PYTHONWARNINGS=ignore
cd benchmarks/measure
python3 gpu_check.py "$@"
