#!/usr/bin/env bash
# Side-by-side frame times: shadelab vs Mesa llvmpipe (OpenGL) vs the euc
# crate, in one run, interleaved, on the same machine. The peers are the
# project's own harnesses in benches/peers, built here.
#
# usage: scripts/bench.sh [--quick] [--repeats R] [--frames N] [--warmup N]
#                         [--only main,tris,res,skips,reference] [--no-peers]
#                         [--shared-peers]
#                         [--baseline COMMIT] [--ref-frames N] [--ref-warmup N]
#                         [--out FILE.md] [--results FILE.jsonl] [--scratch DIR]
#
#   --quick        smoke test: 1 repeat, 5 frames, 1 warm-up frame
#   --repeats R    runs of every configuration, interleaved A B C A B C … [3]
#   --frames N     timed frames per run [20];  --warmup N  untimed frames [3]
#   --only LIST    sections to run (comma-separated) [main,tris,res,skips,reference]
#   --no-peers     shadelab only
#   --shared-peers ../shared/tools/{glref,eucref} instead of benches/peers
#                  (the harnesses the own peers were cross-checked against)
#   --baseline C   also build commit C (in a temporary git worktree, with
#                  this tree's target dir, binary kept in target/bench-baseline/)
#                  and time it in the reference section, interleaved with
#                  this tree: the speed-up is measured side by side in one run
#   --ref-frames N timed frames per reference run [5]; --ref-warmup N [1]
#   --out FILE     also write the markdown tables to FILE
#   --results FILE raw JSON lines [target/bench/results-DATE.jsonl]
#   --scratch DIR  peer builds, OBJs, scene files [target/bench-scratch]
#
# Peers: benches/peers/gl (C; llvmpipe through EGL and OpenGL 3.3 core;
# Debian: gcc make libegl-dev libgl-dev libopengl-dev libgl1-mesa-dri
# libegl-mesa0) and benches/peers/euc (Rust, euc 0.5.3, fetched by cargo),
# built into target/bench-scratch/peers and target/peers. A peer that
# cannot be built or run is left out with a note; shadelab runs anyway.
# The sphere OBJs come from `shadelab mesh`; the bunny of case (d) from
# ../shared/meshes (skipped when absent).
#
# Environment: GLREF=/path/to/glpeer and EUCREF=/path/to/eucpeer use prebuilt
# peers (glref/eucref work too); BENCH_SHARED=DIR replaces ../shared
# (meshes/, and tools/ for --shared-peers).
#
# Sections:
#   main   (a) 1920x1080 sphere:256x128 phong, (b) gouraud, (c) 1920x1080
#          sphere:1024x512 phong, (d) 512x512 Stanford bunny phong; shadelab
#          1/2 threads, llvmpipe LP_NUM_THREADS=1/2, euc 1 thread.
#   tris   1920x1080 phong, 2 threads, sphere:16x8 … sphere:1024x512.
#   res    sphere:256x128 phong, 2 threads, 256x256 … 3840x2160.
#   skips  shadelab, 1 thread, 1920x1080 sphere:256x128: one sphere vs ten
#          overlapping spheres back-to-front / front-to-back, ks 0 vs 0.5,
#          gouraud vs phong, exact-hit vs phong.
#   reference  `shadelab bench --shading reference` at 512x512, 4x4 samples,
#          the default sphere:16x8 and torus:48x24, 1 and 2 threads; with
#          --baseline, the baseline commit's binary beside each run.
# Each table cell is the median over the repeats of each run's median frame.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"

REPEATS=3
FRAMES=20
WARMUP=3
ONLY=main,tris,res,skips,reference
PEERS=1
SHARED_PEERS=0
BASELINE=
REF_FRAMES=5
REF_WARMUP=1
OUT=
RESULTS=
SCRATCH=$ROOT/target/bench-scratch

die() {
    echo "bench.sh: $*" >&2
    exit 1
}
need_arg() { [[ $# -ge 2 && -n $2 ]] || die "$1 needs a value"; }
while [[ $# -gt 0 ]]; do
    case $1 in
    --quick)
        REPEATS=1 FRAMES=5 WARMUP=1
        shift
        ;;
    --repeats) need_arg "$@"; REPEATS=$2; shift 2 ;;
    --frames) need_arg "$@"; FRAMES=$2; shift 2 ;;
    --warmup) need_arg "$@"; WARMUP=$2; shift 2 ;;
    --only) need_arg "$@"; ONLY=$2; shift 2 ;;
    --no-peers) PEERS=0; shift ;;
    --shared-peers) SHARED_PEERS=1; shift ;;
    --baseline) need_arg "$@"; BASELINE=$2; shift 2 ;;
    --ref-frames) need_arg "$@"; REF_FRAMES=$2; shift 2 ;;
    --ref-warmup) need_arg "$@"; REF_WARMUP=$2; shift 2 ;;
    --out) need_arg "$@"; OUT=$2; shift 2 ;;
    --results) need_arg "$@"; RESULTS=$2; shift 2 ;;
    --scratch) need_arg "$@"; SCRATCH=$2; shift 2 ;;
    -h | --help)
        sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'
        exit 0
        ;;
    *) die "unknown option $1 (see --help)" ;;
    esac
done
for v in REPEATS FRAMES REF_FRAMES; do
    [[ ${!v} =~ ^[1-9][0-9]*$ ]] || die "${v,,} must be a positive integer"
done
[[ $WARMUP =~ ^[0-9]+$ ]] || die "warmup must be a non-negative integer"
[[ $REF_WARMUP =~ ^[0-9]+$ ]] || die "ref-warmup must be a non-negative integer"
[[ $WARMUP -ge 1 ]] || echo "bench.sh: note: --warmup 0 times llvmpipe's shader JIT" >&2
has() { [[ ,$ONLY, == *,$1,* ]]; }
for s in ${ONLY//,/ }; do
    case $s in main | tris | res | skips | reference) ;; *) die "unknown section $s" ;; esac
done
[[ -z $BASELINE ]] || has reference || die "--baseline times the reference section: add it to --only"

# Only the main table and the curves use the peers.
has main || has tris || has res || PEERS=0
for tool in cargo git python3 timeout; do
    command -v "$tool" >/dev/null || die "$tool not found"
done

mkdir -p "$SCRATCH" "$ROOT/target/bench"
SCRATCH=$(cd "$SCRATCH" && pwd)
RESULTS=${RESULTS:-$ROOT/target/bench/results-$(date +%Y%m%d-%H%M%S).jsonl}
: >"$RESULTS"
LOGDIR=$SCRATCH/logs
mkdir -p "$LOGDIR"
T0=$SECONDS

# ---------------------------------------------------------------- builds
# The baseline commit first: checked out in a temporary git worktree and
# built in this tree's target dir (the dependencies are shared, only the
# crate compiles; no second target dir), its binary kept as
# target/bench-baseline/shadelab-SHORT for later runs. This tree's build
# comes after, so target/release/shadelab is this tree's.
BASE_BIN=
BASE_SHORT=
if [[ -n $BASELINE ]]; then
    BASE_SHORT=$(git -C "$ROOT" rev-parse --short "$BASELINE^{commit}" 2>/dev/null) ||
        die "--baseline $BASELINE is not a commit of this repository"
    BASE_DIR=$ROOT/target/bench-baseline
    BASE_BIN=$BASE_DIR/shadelab-$BASE_SHORT
    if [[ ! -x $BASE_BIN ]]; then
        echo "== building the baseline $BASE_SHORT (release)" >&2
        mkdir -p "$BASE_DIR"
        BASE_SRC=$(mktemp -d "${TMPDIR:-/tmp}/shadelab-baseline-XXXXXX")
        rmdir "$BASE_SRC"
        cleanup_baseline() {
            git -C "$ROOT" worktree remove --force "$BASE_SRC" >/dev/null 2>&1 || rm -rf "$BASE_SRC"
            git -C "$ROOT" worktree prune
        }
        trap cleanup_baseline EXIT
        git -C "$ROOT" worktree add --detach "$BASE_SRC" "$BASE_SHORT" >"$LOGDIR/baseline-worktree.log" 2>&1 ||
            die "git worktree add failed (log: $LOGDIR/baseline-worktree.log)"
        if ! (cd "$BASE_SRC" && CARGO_INCREMENTAL=0 CARGO_TARGET_DIR=$ROOT/target \
            cargo build --release --bin shadelab) >"$LOGDIR/baseline-build.log" 2>&1; then
            tail -n 30 "$LOGDIR/baseline-build.log" >&2
            die "baseline build failed (log: $LOGDIR/baseline-build.log)"
        fi
        cp "$ROOT/target/release/shadelab" "$BASE_BIN.tmp"
        mv "$BASE_BIN.tmp" "$BASE_BIN"
        cleanup_baseline
        trap - EXIT
    fi
    echo "== baseline: $BASE_BIN" >&2
fi

echo "== building shadelab (release)" >&2
if ! CARGO_INCREMENTAL=0 cargo build --release --bin shadelab >"$LOGDIR/shadelab-build.log" 2>&1; then
    tail -n 30 "$LOGDIR/shadelab-build.log" >&2
    die "shadelab build failed (log: $LOGDIR/shadelab-build.log)"
fi
SHADELAB=$ROOT/target/release/shadelab
[[ -x $SHADELAB ]] || die "$SHADELAB missing after the build"

SHARED=${BENCH_SHARED:-$ROOT/../shared}
GLREF=${GLREF:-}
EUCREF=${EUCREF:-}
GL_PKGS="gcc make libegl-dev libgl-dev libopengl-dev libgl1-mesa-dri libegl-mesa0"
PEER_DIR=$SCRATCH/peers
# The project's own peers (benches/peers): glpeer (C, llvmpipe through
# EGL + OpenGL 3.3 core) and eucpeer (Rust, euc 0.5.3, its own workspace,
# built into target/peers). A peer that cannot be built is left out with
# a note of what it needs; shadelab still runs.
build_own_peers() {
    mkdir -p "$PEER_DIR"
    if [[ -z $GLREF ]]; then
        echo "== building benches/peers/gl (llvmpipe) into $PEER_DIR" >&2
        local missing=
        for t in gcc make; do command -v "$t" >/dev/null || missing+=" $t"; done
        if [[ -z $missing ]] &&
            ! printf '#include <EGL/egl.h>\n#include <EGL/eglext.h>\n#include <GL/glcorearb.h>\n' |
            gcc -E -x c - >/dev/null 2>&1; then
            missing=" the EGL/GL headers"
        fi
        if [[ -n $missing ]]; then
            echo "bench.sh: no llvmpipe peer: missing$missing; on Debian: apt-get install $GL_PKGS" >&2
        elif make -s -C "$ROOT/benches/peers/gl" O="$PEER_DIR" >"$LOGDIR/glpeer-build.log" 2>&1; then
            GLREF=$PEER_DIR/glpeer
        else
            echo "bench.sh: benches/peers/gl failed to build (log: $LOGDIR/glpeer-build.log);" \
                "it needs $GL_PKGS; skipping llvmpipe" >&2
        fi
    fi
    if [[ -z $EUCREF ]]; then
        echo "== building benches/peers/euc (euc 0.5.3) into target/peers" >&2
        if CARGO_INCREMENTAL=0 cargo build --release --locked --quiet \
            --manifest-path "$ROOT/benches/peers/euc/Cargo.toml" \
            --target-dir "$ROOT/target/peers" >"$LOGDIR/eucpeer-build.log" 2>&1; then
            EUCREF=$ROOT/target/peers/release/eucpeer
        else
            tail -n 5 "$LOGDIR/eucpeer-build.log" | sed 's/^/    /' >&2
            echo "bench.sh: benches/peers/euc failed to build (log: $LOGDIR/eucpeer-build.log;" \
                "the first build fetches euc from crates.io); skipping euc" >&2
        fi
    fi
}
# ../shared/tools/{glref,eucref}, the harnesses the own peers were
# cross-checked against: copied to the scratch dir and built there.
build_shared_peers() {
    if [[ ! -d $SHARED/tools ]]; then
        echo "bench.sh: --shared-peers: $SHARED/tools is missing; no peers" >&2
        return
    fi
    mkdir -p "$PEER_DIR"
    for t in glref eucref; do
        [[ -d $SHARED/tools/$t ]] || continue
        # cp -a keeps mtimes, so make/cargo rebuild only on change;
        # the originals are read-only.
        chmod -R u+w "$PEER_DIR/$t" 2>/dev/null || true
        cp -a "$SHARED/tools/$t" "$PEER_DIR/"
        chmod -R u+w "$PEER_DIR/$t"
    done
    if [[ -z $GLREF && -d $PEER_DIR/glref ]]; then
        echo "== building glref (llvmpipe) from $SHARED/tools/glref in $PEER_DIR" >&2
        if make -s -C "$PEER_DIR/glref" >"$LOGDIR/glref-build.log" 2>&1; then
            GLREF=$PEER_DIR/glref/glref
        else
            echo "bench.sh: glref build failed (see $LOGDIR/glref-build.log); skipping llvmpipe" >&2
        fi
    fi
    if [[ -z $EUCREF && -d $PEER_DIR/eucref ]]; then
        echo "== building eucref (euc) from $SHARED/tools/eucref in $PEER_DIR" >&2
        if (cd "$PEER_DIR/eucref" && cargo build --release --quiet) \
            >"$LOGDIR/eucref-build.log" 2>&1; then
            EUCREF=$PEER_DIR/eucref/target/release/eucref
        else
            echo "bench.sh: eucref build failed (see $LOGDIR/eucref-build.log); skipping euc" >&2
        fi
    fi
}
if [[ $PEERS == 1 ]]; then
    if [[ -z $GLREF || -z $EUCREF ]]; then
        if [[ $SHARED_PEERS == 1 ]]; then build_shared_peers; else build_own_peers; fi
    fi
else
    GLREF= EUCREF=
    echo "== no peers needed or wanted: shadelab only" >&2
fi
for v in GLREF EUCREF; do
    if [[ -n ${!v} && ! -x ${!v} ]]; then
        echo "bench.sh: ${!v} is not executable; skipping it" >&2
        printf -v "$v" ''
    fi
done
BUNNY=$SHARED/meshes/models/stanford-bunny/stanford-bunny.obj
[[ -f $BUNNY ]] || {
    BUNNY=
    echo "== the Stanford bunny (../shared/meshes) is missing: case (d) skipped" >&2
}

# ---------------------------------------------------------------- inputs
# The peers read OBJs: shadelab writes its own sphere:SxR (same vertices,
# normals and triangle order as the built-in mesh it renders).
sphere_obj() { # S R -> path of the OBJ (generated once, cached)
    local f=$SCRATCH/sphere$1x$2.obj
    if [[ ! -s $f ]]; then
        "$SHADELAB" mesh --mesh "sphere:$1x$2" -o "$f" >"$LOGDIR/mesh.log" 2>&1 ||
            die "shadelab mesh --mesh sphere:$1x$2 failed (log: $LOGDIR/mesh.log)"
    fi
    echo "$f"
}
scene_toml() { # NAME ORDER(one|b2f|f2b) -> ten (or one) overlapping spheres
    local f=$SCRATCH/$1.toml z zs
    case $2 in
    one) zs=0 ;;
    b2f) zs="-9 -8 -7 -6 -5 -4 -3 -2 -1 0" ;; # nearest drawn last: all shaded
    f2b) zs="0 -1 -2 -3 -4 -5 -6 -7 -8 -9" ;; # nearest first: depth test rejects
    esac
    {
        echo "# generated by scripts/bench.sh: sphere:256x128 at z = $zs (camera at z = 3)"
        echo "width = 1920"
        echo "height = 1080"
        for z in $zs; do
            printf '\n[[object]]\nmesh = "sphere:256x128"\ntranslate = [0, 0, %s]\nscale = [1, 1, 1]\n' "$z"
        done
    } >"$f"
    echo "$f"
}
merged_toml() { # NAME -> the ten spheres of `scene_toml NAME b2f` merged into ONE OBJ
    # (the farthest sphere's triangles first), and a scene of it alone
    local f=$SCRATCH/$1.toml obj=$SCRATCH/$1.obj one=$SCRATCH/$1-one.obj
    if [[ ! -s $obj ]]; then
        "$SHADELAB" mesh --mesh sphere:256x128 -o "$one" >/dev/null 2>&1 || die "shadelab mesh failed"
        awk -v zs="-9 -8 -7 -6 -5 -4 -3 -2 -1 0" '
            $1 == "v" { nv++; x[nv] = $2; y[nv] = $3; z[nv] = $4 }
            $1 == "vn" { nn++; n[nn] = $2 " " $3 " " $4 }
            $1 == "f" { nf++; split($2, a, "/"); split($3, b, "/"); split($4, c, "/"); fa[nf] = a[1]; fb[nf] = b[1]; fc[nf] = c[1] }
            END {
                k = split(zs, dz, " ")
                for (i = 1; i <= k; i++) for (j = 1; j <= nv; j++) printf "v %s %s %.9g\n", x[j], y[j], z[j] + dz[i]
                for (i = 1; i <= k; i++) for (j = 1; j <= nn; j++) print "vn " n[j]
                for (i = 1; i <= k; i++) for (j = 1; j <= nf; j++) {
                    o = (i - 1) * nv
                    printf "f %d//%d %d//%d %d//%d\n", fa[j] + o, fa[j] + o, fb[j] + o, fb[j] + o, fc[j] + o, fc[j] + o
                }
            }' "$one" >"$obj.tmp" || die "merging $one failed"
        mv "$obj.tmp" "$obj"
    fi
    printf '# generated by scripts/bench.sh: ten sphere:256x128 at z = -9..0 in one OBJ, farthest first\nwidth = 1920\nheight = 1080\n\n[[object]]\nmesh = "%s"\n' "$obj" >"$f"
    echo "$f"
}

# A built llvmpipe peer still needs Mesa's EGL and llvmpipe at run time:
# one tiny frame tells.
if [[ -n $GLREF ]] && ! "$GLREF" --require-llvmpipe --obj "$(sphere_obj 16 8)" --frames 1 --warmup 0 \
    >/dev/null 2>"$LOGDIR/llvmpipe-probe.log"; then
    tail -n 3 "$LOGDIR/llvmpipe-probe.log" | sed 's/^/    /' >&2
    echo "bench.sh: $GLREF does not run on llvmpipe here (Debian: apt-get install libegl-mesa0" \
        "libgl1-mesa-dri); skipping llvmpipe" >&2
    GLREF=
fi
echo "== peers: llvmpipe ${GLREF:-(none)}, euc ${EUCREF:-(none)}" >&2

# ---------------------------------------------------------------- runner
N_RUN=0
N_FAIL=0
# run SECTION CASE TOOL THREADS CMD... : one run, one JSON line in $RESULTS.
run() {
    local section=$1 case=$2 tool=$3 threads=$4 rep=$5
    shift 5
    local log=$LOGDIR/$section-$case-$tool-t$threads-r$rep
    local out pixels load rc=0
    load=$(cut -d' ' -f1 /proc/loadavg 2>/dev/null || echo null)
    timeout 900 "$@" >"$log.out" 2>"$log.err" || rc=$?
    out=$(grep '^{' "$log.out" | tail -n 1 || true)
    N_RUN=$((N_RUN + 1))
    if [[ $rc -ne 0 || -z $out ]]; then
        N_FAIL=$((N_FAIL + 1))
        echo "bench.sh: FAILED (exit $rc): $section/$case $tool t$threads: $*" >&2
        tail -n 5 "$log.err" | sed 's/^/    /' >&2
        out=null
    fi
    pixels=$(sed -n 's/.* \([0-9]*\) pixels shaded.*/\1/p' "$log.err" | tail -n 1)
    printf '{"section":"%s","case":"%s","tool":"%s","threads":%s,"rep":%s,"pixels_shaded":%s,"load1":%s,"out":%s}\n' \
        "$section" "$case" "$tool" "$threads" "$rep" "${pixels:-null}" "$load" "$out" >>"$RESULTS"
    printf '  %-6s %-22s %-9s t%s r%s  %s ms\n' "$section" "$case" "$tool" "$threads" "$rep" \
        "$(sed -n 's/.*"\(frame\|draw\)_ms_median":\([0-9.]*\).*/\2/p' <<<"$out")" >&2
}
SL=(bench --frames "$FRAMES" --warmup "$WARMUP")
GL=(--require-llvmpipe --frames "$FRAMES" --warmup "$WARMUP")
EU=(--frames "$FRAMES" --warmup "$WARMUP")
shadelab() { # section case threads shading args...
    run "$1" "$2" shadelab "$3" "$rep" "$SHADELAB" "${SL[@]}" --threads "$3" --shading "$4" "${@:5}"
}
llvmpipe() { # section case threads mode args...
    [[ -n $GLREF ]] || return 0
    run "$1" "$2" llvmpipe "$3" "$rep" env LP_NUM_THREADS="$3" "$GLREF" "${GL[@]}" --mode "$4" "${@:5}"
}
euc() { # section case threads mode args...
    [[ -n $EUCREF ]] || return 0
    run "$1" "$2" euc "$3" "$rep" "$EUCREF" "${EU[@]}" --threads "$3" --mode "$4" "${@:5}"
}

{
    echo "# shadelab benchmark run $(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "commit $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo '?')$(git -C "$ROOT" diff --quiet 2>/dev/null || echo ' (dirty)'), $(rustc --version)"
    echo "cpu: $(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1), $(nproc) logical cpus"
    echo "repeats $REPEATS, frames $FRAMES, warm-up $WARMUP; llvmpipe: ${GLREF:-none}; euc: ${EUCREF:-none}"
    if has reference; then
        echo "reference: frames $REF_FRAMES, warm-up $REF_WARMUP; baseline: ${BASE_SHORT:-none}"
    fi
} >"$SCRATCH/header.txt"

# ---------------------------------------------------------------- main table
if has main; then
    echo "== main table (interleaved, $REPEATS repeat(s))" >&2
    if [[ -n $GLREF || -n $EUCREF ]]; then
        S256=$(sphere_obj 256 128)
        S1024=$(sphere_obj 1024 512)
    fi
    HD=(--width 1920 --height 1080)
    BV=(--width 512 --height 512 --eye 0,0.1,0.25 --target -0.02,0.1,0 --fov 40)
    for c in a b c d; do
        case $c in
        a) mode=phong SMESH=(--mesh sphere:256x128 "${HD[@]}") PMESH=(--obj "${S256:-}" "${HD[@]}") ;;
        b) mode=gouraud SMESH=(--mesh sphere:256x128 "${HD[@]}") PMESH=(--obj "${S256:-}" "${HD[@]}") ;;
        c) mode=phong SMESH=(--mesh sphere:1024x512 "${HD[@]}") PMESH=(--obj "${S1024:-}" "${HD[@]}") ;;
        d)
            [[ -n $BUNNY ]] || continue
            mode=phong SMESH=(--mesh "$BUNNY" "${BV[@]}") PMESH=(--obj "$BUNNY" "${BV[@]}")
            ;;
        esac
        for rep in $(seq 1 "$REPEATS"); do
            shadelab main "$c" 1 "$mode" "${SMESH[@]}"
            shadelab main "$c" 2 "$mode" "${SMESH[@]}"
            llvmpipe main "$c" 1 "$mode" "${PMESH[@]}"
            llvmpipe main "$c" 2 "$mode" "${PMESH[@]}"
            euc main "$c" 1 "$mode" "${PMESH[@]}"
        done
    done
fi

# ---------------------------------------------------------------- scaling
if has tris; then
    echo "== frame time vs triangle count (1920x1080 phong, 2 threads)" >&2
    for sr in 16x8 32x16 64x32 128x64 256x128 512x256 1024x512; do
        obj=
        [[ -z $GLREF ]] || obj=$(sphere_obj "${sr%x*}" "${sr#*x}")
        for rep in $(seq 1 "$REPEATS"); do
            shadelab tris "$sr" 2 phong --mesh "sphere:$sr" --width 1920 --height 1080
            llvmpipe tris "$sr" 2 phong --obj "$obj" --width 1920 --height 1080
        done
    done
fi
if has res; then
    echo "== frame time vs resolution (sphere:256x128 phong, 2 threads)" >&2
    obj=
    [[ -z $GLREF ]] || obj=$(sphere_obj 256 128)
    for wh in 256x256 512x512 1280x720 1920x1080 3840x2160; do
        for rep in $(seq 1 "$REPEATS"); do
            shadelab res "$wh" 2 phong --mesh sphere:256x128 --width "${wh%x*}" --height "${wh#*x}"
            llvmpipe res "$wh" 2 phong --obj "$obj" --width "${wh%x*}" --height "${wh#*x}"
        done
    done
fi

# ---------------------------------------------------------------- skips
if has skips; then
    echo "== skips (shadelab, 1920x1080 sphere:256x128, 1 thread)" >&2
    ONE=$(scene_toml one1 one)
    B2F=$(scene_toml ten_b2f b2f)
    F2B=$(scene_toml ten_f2b f2b)
    MERGED=$(merged_toml ten_merged)
    for rep in $(seq 1 "$REPEATS"); do
        shadelab skips one_phong 1 phong --scene "$ONE"
        shadelab skips ten_back_to_front 1 phong --scene "$B2F"
        shadelab skips ten_front_to_back 1 phong --scene "$F2B"
        shadelab skips ten_merged_back_to_front 1 phong --scene "$MERGED"
        shadelab skips one_phong_ks0 1 phong --scene "$ONE" --ks 0
        shadelab skips one_gouraud 1 gouraud --scene "$ONE"
        shadelab skips one_gouraud_ks0 1 gouraud --scene "$ONE" --ks 0
        shadelab skips one_exact_hit 1 exact-hit --scene "$ONE"
    done
fi

# ---------------------------------------------------------------- reference
if has reference; then
    echo "== reference (512x512, 4x4 samples${BASE_SHORT:+, baseline $BASE_SHORT interleaved})" >&2
    RF=(bench --frames "$REF_FRAMES" --warmup "$REF_WARMUP" --shading reference)
    for rep in $(seq 1 "$REPEATS"); do
        for c in sphere torus; do
            case $c in
            sphere) MESH=(--mesh sphere:16x8) ;;
            torus) MESH=(--mesh torus:48x24) ;;
            esac
            for t in 1 2; do
                run reference "$c" shadelab "$t" "$rep" "$SHADELAB" "${RF[@]}" --threads "$t" "${MESH[@]}"
                if [[ -n $BASE_BIN ]]; then
                    run reference "$c" baseline "$t" "$rep" "$BASE_BIN" "${RF[@]}" --threads "$t" "${MESH[@]}"
                fi
            done
        done
    done
fi

# ---------------------------------------------------------------- report
ELAPSED=$((SECONDS - T0))
echo "wall time ${ELAPSED}s (builds included), $N_RUN runs, $N_FAIL failed" >>"$SCRATCH/header.txt"
REPORT=$SCRATCH/report.md
python3 "$ROOT/scripts/bench_report.py" --header "$SCRATCH/header.txt" "$RESULTS" >"$REPORT"
cat "$REPORT"
if [[ -n $OUT ]]; then
    cp "$REPORT" "$OUT"
    echo "== tables written to $OUT" >&2
fi
echo "== raw JSON lines: $RESULTS" >&2
[[ $N_FAIL -eq 0 ]] || die "$N_FAIL of $N_RUN runs failed"
