#!/usr/bin/env bash
# SPDX-License-Identifier: BSD-3-Clause
# The main job on a built-in default input: a virtual turntable scan of a 1.75 m human figure
# (man.off from Debian's libcgal-demo) in 36 frames of a simulated Kinect v2 on a simulated
# turntable (no waiting), processed into a watertight mesh with a JSON report. Then the older
# demos: normals of a real Kinect scan and tabletop segmentation.
set -euo pipefail
build=${1:-build}
pk="$build/apps/cli/pointkit"
out=${POINTKIT_DEMO_OUT:-out/demo}
mkdir -p "$out"

cgal=/usr/share/doc/libcgal-dev/data.tar.gz
[ -f "$cgal" ] || cgal=/usr/share/doc/libcgal-demo/data.tar.gz
if [ -f "$cgal" ]; then
  tar -xzf "$cgal" -C "$out" data/meshes/man.off
  rm -rf "$out/man.session"
  echo "demo: turntable scan of man.off (36 frames, Kinect v2 model, simulated table)"
  "$pk" scan --camera "virtual:$out/data/meshes/man.off" --up z --height 1.75 \
    --turntable sim --frames 36 -o "$out/man.stl" --report "$out/man-report.json" --evaluate
  echo "demo: wrote $out/man.stl (watertight mesh), $out/man-report.json, frames in $out/man.session"
else
  echo "demo: libcgal-demo is not installed (apt-get install libcgal-demo): no turntable scan"
fi
data=${POINTKIT_DATA_DIR:-../shared/data}
scene="$data/pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd"
if [ -f "$scene" ]; then
  input="$scene"
  radius=0.01
  echo "demo: real Kinect scene $input"
else
  input="$out/sphere.pcd"
  radius=0.01
  echo "demo: $data not found; generating a noisy sphere instead"
  "$pk" generate sphere -o "$input" --points 200000 --size 0.1 --noise 0.0005 --seed 7
fi
"$pk" info "$input"
"$pk" normals "$input" -o "$out/normals.pcd" --radius "$radius"
"$pk" info "$out/normals.pcd"
echo "demo: wrote $out/normals.pcd (x y z normal_x normal_y normal_z curvature; loads in PCL as PointNormal)"

# Preprocessing and segmentation, the front end of the recognition pipeline: down-sample, remove
# outliers, then find the objects standing on the table.
mug="$data/pcl-test/table_scene_mug_stereo_textured.pcd"
if [ -f "$mug" ]; then
  echo "demo: tabletop segmentation of $mug"
  "$pk" filter voxel "$mug" -o "$out/mug_voxel.pcd" --leaf 0.005
  "$pk" filter sor "$out/mug_voxel.pcd" -o "$out/mug_clean.pcd" -k 50 --stddev 1.0
  "$pk" segment tabletop "$mug" -o "$out/objects.pcd" --split
fi
