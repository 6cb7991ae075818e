#!/usr/bin/env bash
# Install pdlab's Debian 12 packages (when missing), configure and build into build/.
# Idempotent: a second call only rebuilds what changed. Runs as root or through sudo.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  g++ cmake make pkg-config
  libsundials-dev        # ARKODE explicit integrators (SUNDIALS 6.4)
  libeigen3-dev          # Eigen 3.4
  libtomlplusplus-dev    # experiment files (TOML++ 3.3)
  libcli11-dev           # the command line (CLI11 2.1)
  libfmt-dev             # formatting (fmt 9)
  libhdf5-dev hdf5-tools # field output (HDF5 1.10, C API) and h5dump for its tests
  nlohmann-json3-dev     # summary.json, sweep indexes
  doctest-dev            # tests
  libopenmpi-dev openmpi-bin  # MPI domain decomposition: mpirun -np N pdlab run (docs/scaling.md)
  libbenchmark-dev       # pdlab bench (Google Benchmark)
  python3 python3-matplotlib python3-h5py python3-numpy  # the pictures
  python3-markdown       # report/index.html from report/index.md (pdlab reproduce)
  pybind11-dev python3-pybind11 python3-dev  # the Python package pdlab (python/, docs/python.md)
  python3-pytest         # its tests (tests/python/, run by ctest)
  python3-pandas         # pdlab.sweep returns a DataFrame when pandas is there (a list of dicts otherwise)
  clang libomp-dev libclang-rt-14-dev  # .ci/run's fuzz smoke: clang 14, its OpenMP, libFuzzer and the sanitizers
  libgmsh-dev            # the optional mesh reader (Gmsh 4.8, GPL-2.0-or-later: a binary built with it falls under it)
)

missing=()
for p in "${PACKAGES[@]}"; do
  [[ "$p" == \#* ]] && continue
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""
  [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  echo "pdlab setup: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"

# `import pdlab` for /usr/bin/python3 from any folder: a .pth file in its site folder naming this
# build's package folder (as root; otherwise the line to put in PYTHONPATH).
if [[ -d build/python/pdlab ]]; then
  pkg_parent="$(pwd)/build/python"
  site="$(/usr/bin/python3 -c 'import sys; print(f"/usr/local/lib/python{sys.version_info[0]}.{sys.version_info[1]}/dist-packages")')"
  if [[ $(id -u) -eq 0 ]] && mkdir -p "$site" && echo "$pkg_parent" > "$site/pdlab-build.pth"; then
    echo "pdlab setup: /usr/bin/python3 imports pdlab from $pkg_parent ($site/pdlab-build.pth)"
  else
    echo "pdlab setup: for import pdlab, export PYTHONPATH=$pkg_parent"
  fi
fi
