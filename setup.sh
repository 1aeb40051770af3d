#!/bin/sh
# Installs the dependencies, builds taskphase and its Python package (Release, in build/; the
# package in build/python) and runs the main job.
set -eu
cd "$(dirname "$0")"

./tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j2 --target user_programs

# The main job: a short temporal-phasing experiment on the tank domain, logged into results.db.
./build/shell/taskphase run scripts/quickstart.lua db=results.db
