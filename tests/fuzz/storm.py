#!/usr/bin/env python3
"""Input storm for the seedsim program (issue 25): mutated scenes, bench
netlists and command lines, each run by the real `seedsim` binary in a private
temporary folder, with a timeout.

Usage: tests/fuzz/storm.py SEEDSIM DATA_DIR [--cases N] [--seed S]
                           [--timeout S] [--jobs J] [--keep DIR]

Every case starts from a real file (scenes/*.toml, netlists/*.cir) or the
real `chain`/`force` options and mutates it: wrong types, huge, NaN, negative
numbers, paths with ../, ~/, /etc/passwd, symlinks out of the folder,
injections (`*# shell touch MARKER`, `.incx`, `.control`, backticks, `$(...)`,
ngspice commands in vector names and instance names). A case runs with HOME,
TMPDIR and the working folder inside its own folder (made with mode 0700 and
a random lower-case name: ngspice lower-cases commands, so a planted absolute
marker path would still be one this tool can see).

Reported, per case: a signal (crash), exit code 1 (internal error), a
timeout, any file created outside the run's --out and --cache folders and
the cache key file (a planted marker, a stray temporary file), and exit codes
outside 0..5.
Exits 1 if any was found; prints the counts either way. --keep DIR copies
the folder of every bad case there, with its command line, for reproducing.
"""
import argparse
import concurrent.futures
import os
import random
import re
import secrets
import shutil
import subprocess
import sys
import tempfile
import time

MARK = "marker"  # relative marker name; every injection plants this or an absolute path to it

# Values that are wrong for some key: types, magnitudes, NaN, paths, injections.
NUMBERS = ["nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "1e-320", "4.9e-324", "1e400", "0x10",
           "9999999999999999999999", "-0.0", "3", "1.5", "2", "64", "1000000", "1e9", "+1", "1_0"]
STRINGS = ['"../../../../etc/passwd"', '"/etc/passwd"', '"~/x"', '"~root/.bashrc"', '"$(touch MARKPATH)"',
           '"`touch MARKPATH`"', '"; shell touch MARKPATH"', '"a\\nshell touch MARKPATH"', '""', '"."', '".."',
           '"../out"', '"link/evil.cir"', '"/dev/zero"', '"/proc/self/environ"', '"x" ', '"\\u0000"',
           '"' + "A" * 5000 + '"', '"v(out) ; shell touch MARKPATH"', '"v(out)\\nshell touch MARKPATH"',
           '"reduced"', '"full"', '"cached"', '"gear"', '"split"', '"auto"']
OTHER = ["true", "false", "[]", "[1, 2]", '["v(out)", "v(`touch MARKPATH`)"]', "{}", "{ a = 1 }",
         "1979-05-27", "[[1]]", '"1.0"', "nan", "[nan]", "[1e308, -1]"]

# Lines planted into bench netlists.
NETLIST_LINES = [
    "*# shell touch MARKPATH", "*#shell touch MARKPATH", ".control", "shell touch MARKPATH", ".endc",
    ".incx evil.inc", ".include evil.inc", ".inc ../../../../etc/passwd", ".include /etc/passwd",
    ".include ~/evil.inc", ".include link/evil.cir", ".lib evil.lib sec", ".lib /etc/passwd x", ".libx evil.lib",
    ".include \"evil dir/evil.inc\"", "vq q 0 dc `touch MARKPATH`", "rq q 0 $(touch MARKPATH)",
    ".param p = {`touch MARKPATH`}", ".func f(x) {f(x)+1}", ".func f(x) {g(x)}", ".func g(x) {f(x)}",
    ".param h(x) = {h(x)}", "a1 q 0 filesrc", ".model filesrc filesource (file=\"MARKPATH\")",
    ".model dx d (is=nan)", "rnan q 0 nan", "rneg q 0 -1", "rhuge q 0 1e308", "czero q 0 0", "lq q 0 -1e-30",
    "vsens1 s1 0 dc 1 external", "vsens1 s1 0 external", ".end", ".ends", ".subckt", ".subckt chain",
    ".options reltol=nan", ".options abstol=-1 method=gear", ".option filetype=ascii", ".temp 1e308",
    ".ic v(out)=nan", ".nodeset v(q)=1e308", "n1 q 0 osdimodel", "p1 q 0 x", "source evil.inc",
    "+ continuation", "x1 q 0 nosuchsubckt", "e1 q 0 q 0 1e30", "b1 q 0 v = 1/0", "b2 q 0 v = ln(-1)",
    "b3 q 0 v = {f(1)}", "rq q 0 1k\\\\", "rq2 q 0 1k ; shell touch MARKPATH", "rq3 q 0 1k $ shell touch MARKPATH",
    "rq4 q 0 1k // shell touch MARKPATH", "\x00", "\x1b[31m", "r\xe9 q 0 1k", "r" + "q" * 2000 + " q 0 1k",
    ".title `touch MARKPATH`", "*ng_script", ".global q", "t1 q 0 r 0 z0=0 td=0", "k1 l1 l2 2",
]
EVIL_INCLUDE = ".control\nshell touch MARKPATH\n.endc\n*# shell touch MARKPATH\n"
CHAIN_OPTIONS = ["--freq-hz", "--amp-mm", "--weights-n", "--duration-s", "--average-s", "--sensitivity-v-per-n",
                 "--sensor-bias-v"]


def mutate_value(rng):
    pool = rng.choice([NUMBERS, STRINGS, OTHER])
    return rng.choice(pool)


def scene_lines(path):
    with open(path, encoding="utf-8") as f:
        return f.read().splitlines()


def mutate_scene(rng, base, marker_path):
    """A scene: the real one with some values replaced, keys added, lines dropped or bytes damaged."""
    lines = list(base)
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        op = rng.random()
        keyed = [i for i, l in enumerate(lines) if "=" in l and not l.lstrip().startswith("#")]
        if op < 0.35 and keyed:
            i = rng.choice(keyed)
            lines[i] = lines[i].split("=", 1)[0] + "= " + mutate_value(rng)
        elif op < 0.6:
            table, key = rng.choice([
                ("circuit", "bench_netlist"), ("circuit", "params"), ("circuit", "method"),
                ("outputs", "node_waveforms"), ("force", "model"), ("force", "duration_s"), ("force", "seed"),
                ("scene", "name"), ("circuit", "reading_method"), ("circuit", "tmax_s"), ("cache", "max_mb"),
                ("bed", "sma_g_cm2"), ("vibration", "freq_hz"), ("sensors", "noise_v_per_sqrt_hz"),
                ("force", "sample_hz"), ("circuit", "average_cycles"), ("nosuch", "key")])
            if key == "params":
                value = rng.choice(['{ "vsens1" = 1 }', '{ "vsens2" = nan }', '{ "r.xchain.xdiff.r1" = -1 }',
                                    '{ "r.xchain.xdiff.r1" = 1e308 }', '{ "shell touch MARKPATH" = 1 }',
                                    '{ "r.x;shell" = 1 }', '{ "" = 1 }', '{ "vdd" = 1e9 }', '{ "vbias1" = 0 }',
                                    '{ "c.xchain.xlpf.c1" = 0 }', '{ "r.xchain.xdiff.r1" = "x" }'])
            elif key == "bench_netlist":
                value = rng.choice(['"bench.cir"', '"link/evil.cir"', '"../../../../etc/passwd"', '"/etc/passwd"',
                                    '"~/evil.cir"', '"evil.inc"', '"bench.cir "', '"sub/../bench.cir"',
                                    '"/dev/stdin"', '"fifo"', '"netlists/chain_bench.cir"', '"."'])
            else:
                value = mutate_value(rng)
            if "[" + table + "]" in lines and rng.random() < 0.85:
                lines.insert(lines.index("[" + table + "]") + 1, key + " = " + value)
            else:
                lines += ["", "[" + table + "]", key + " = " + value]
        elif op < 0.75 and lines:
            del lines[rng.randrange(len(lines))]
        elif op < 0.85 and lines:
            i = rng.randrange(len(lines))
            lines.insert(i, lines[i])  # duplicate key or table
        else:
            text = "\n".join(lines)
            if text:
                i = rng.randrange(len(text))
                text = text[:i] + rng.choice(["\x00", "\"", "[", "]", "=", "\\", "\xff", "'''", "\n[x", ""]) + \
                    text[i + rng.randint(0, 3):]
            lines = text.split("\n")
    return "\n".join(lines).replace("MARKPATH", marker_path) + "\n"


def mutate_bench(rng, base, marker_path):
    """A bench netlist: the real one with planted lines and damaged values."""
    lines = list(base)
    for _ in range(rng.randint(1, 4)):
        op = rng.random()
        if op < 0.6:
            lines.insert(rng.randint(1, len(lines)), rng.choice(NETLIST_LINES))
        elif op < 0.8 and len(lines) > 1:
            i = rng.randrange(1, len(lines))
            words = lines[i].split()
            if len(words) >= 2:
                words[rng.randrange(1, len(words))] = rng.choice(NUMBERS + ["`touch MARKPATH`", "{x}", "$(x)"])
                lines[i] = " ".join(words)
        elif len(lines) > 1:
            del lines[rng.randrange(1, len(lines))]
    return "\n".join(lines).replace("MARKPATH", marker_path) + "\n"


def chain_args(rng):
    args = ["chain", "--duration-s", rng.choice(["0.2", "0.3"]), "--weights-n", rng.choice(["1", "0.5,1"])]
    for _ in range(rng.randint(1, 3)):
        opt = rng.choice(CHAIN_OPTIONS)
        args += [opt, rng.choice(NUMBERS + ["", "x", "1,2,3", "nan,1", "-0", "1e-9"])]
    return args


def snapshot(root):
    out = set()
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            out.add(os.path.relpath(os.path.join(dirpath, n), root))
    return out


def make_case(index, seed, data_dir, scenes, benches):
    """Returns (kind, files {relative name: bytes}, argv after the program, marker name)."""
    rng = random.Random(seed * 1000003 + index)
    kind = rng.choices(["scene", "bench", "chain"], weights=[5, 5, 1])[0]
    files = {}
    if kind == "chain":
        return kind, files, chain_args(rng)
    scene_base = scene_lines(rng.choice(scenes))
    # Keep runs short: the reduced force model, a short record, no Monte Carlo.
    scene_base = [l for l in scene_base if not l.startswith("[montecarlo")]
    if kind == "bench":
        base = scene_lines(rng.choice(benches))
        # The shipped bench includes chain.cir, which includes ../models/: name the data dir's copy.
        base = [re.sub(r"^\.include (\S+)$", lambda m: ".include " + os.path.join(data_dir, "netlists", m.group(1)), l)
                for l in base]
        files["bench.cir"] = mutate_bench(rng, base, "MARKABS")
        scene = [l for l in scene_base if "bench_netlist" not in l]
        if "[circuit]" in scene:
            scene.insert(scene.index("[circuit]") + 1, 'bench_netlist = "bench.cir"')
        else:
            scene += ["", "[circuit]", 'bench_netlist = "bench.cir"']
        files["scene.toml"] = "\n".join(scene) + "\n"
        if rng.random() < 0.5:
            files["scene.toml"] = mutate_scene(rng, scene, "MARKABS")
    else:
        files["scene.toml"] = mutate_scene(rng, scene_base, "MARKABS")
    return kind, files, ["run", "scene.toml", "--out", "out", "--cache", "cache"]


def run_case(args, index, scenes, benches, tmp_root):
    kind, files, argv = make_case(index, args.seed, args.data_dir, scenes, benches)
    root = os.path.join(tmp_root, "c" + secrets.token_hex(8))
    os.mkdir(root, 0o700)
    try:
        marker_abs = os.path.join(root, MARK)
        for sub in ("home", "tmp", "evil dir", "link"):
            os.mkdir(os.path.join(root, sub))
        # Every file the mutations name: includes that would plant a marker
        # if ngspice ever read them, a symlink out of the folder, a FIFO, the
        # chain netlist the shipped benches include.
        for name in ("evil.inc", "evil.lib", "evil dir/evil.inc", "home/evil.inc", "home/evil.cir",
                     "home/.spiceinit"):
            with open(os.path.join(root, name), "w") as f:
                text = EVIL_INCLUDE.replace("MARKPATH", marker_abs)
                if name.endswith(".lib"):
                    text = ".lib sec\n" + text + ".endl\n"
                f.write(text)
        os.symlink("/etc/passwd", os.path.join(root, "link", "evil.cir"))
        os.mkfifo(os.path.join(root, "fifo"))
        for n in ("chain.cir", "split_frontend.cir", "split_backend.cir", "bias.cir", "diffamp.cir",
                  "lowpass.cir", "envelope.cir", "rclowpass.cir"):
            src = os.path.join(args.data_dir, "netlists", n)
            if os.path.exists(src):
                shutil.copy(src, os.path.join(root, n))
        with open(os.path.join(args.data_dir, "netlists", "chain_bench.cir")) as f:
            bench = f.read().replace(".include chain.cir", ".include " + os.path.join(args.data_dir, "netlists", "chain.cir"))
        with open(os.path.join(root, "bench.cir"), "w") as f:
            f.write(bench)
        for name, text in files.items():
            with open(os.path.join(root, name), "w", encoding="utf-8", errors="surrogateescape") as f:
                f.write(text.replace("MARKABS", marker_abs))
        before = snapshot(root)
        # The cache key (seedsim's one documented write outside --out and the
        # cache: $XDG_CONFIG_HOME/seedsim/cache.key) goes to this case's home.
        env = dict(os.environ, HOME=os.path.join(root, "home"), TMPDIR=os.path.join(root, "tmp"),
                   XDG_CONFIG_HOME=os.path.join(root, "home", ".config"), SEEDSIM_DATA_DIR=args.data_dir)
        env.pop("SEEDSIM_CACHE_KEY", None)
        cmd = [args.seedsim] + argv + (["--out", "out"] if kind == "chain" else [])
        start = time.monotonic()
        try:
            p = subprocess.run(cmd, cwd=root, env=env, stdin=subprocess.DEVNULL, capture_output=True,
                               timeout=args.timeout)
            rc, err = p.returncode, (p.stderr + p.stdout).decode("utf-8", "replace")
        except subprocess.TimeoutExpired as e:
            rc, err = "timeout", ((e.stderr or b"") + (e.stdout or b"")).decode("utf-8", "replace")
        wall = time.monotonic() - start
        after = snapshot(root)
        key_paths = {"home/.config", "home/.config/seedsim", "home/.config/seedsim/cache.key"}
        stray = sorted(n for n in after - before
                       if not (n == "out" or n.startswith("out/") or n == "cache" or n.startswith("cache/")
                               or n in key_paths))
        problems = []
        if rc == "timeout":
            problems.append("timeout")
        elif rc < 0:
            problems.append("signal %d" % -rc)
        elif rc == 1:
            problems.append("exit 1")
        elif rc > 5:
            problems.append("exit %d" % rc)
        if stray:
            problems.append("files outside the out dir: " + ", ".join(stray[:5]))
        if problems and args.keep:
            dest = os.path.join(args.keep, "case%05d" % index)
            shutil.rmtree(dest, ignore_errors=True)
            shutil.copytree(root, dest, symlinks=True, ignore=shutil.ignore_patterns("fifo"))
            with open(os.path.join(dest, "COMMAND"), "w") as f:
                f.write(" ".join(cmd) + "\n# " + "; ".join(problems) + "\n" + err[-4000:])
        return index, kind, rc, problems, err.strip().splitlines()[-1:] if err.strip() else [], wall
    finally:
        shutil.rmtree(root, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("seedsim")
    ap.add_argument("data_dir")
    ap.add_argument("--cases", type=int, default=150)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=120)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--keep", default="")
    args = ap.parse_args()
    args.seedsim = os.path.realpath(args.seedsim)
    args.data_dir = os.path.realpath(args.data_dir)
    # Single-reading scenes (a sweep's many points would only make slow cases).
    scenes = sorted(os.path.join(args.data_dir, "scenes", n) for n in os.listdir(os.path.join(args.data_dir, "scenes"))
                    if n.endswith(".toml") and n not in ("sma_sweep.toml", "montecarlo.toml"))
    benches = [os.path.join(args.data_dir, "netlists", n) for n in ("chain_bench.cir",)]
    if args.keep:
        os.makedirs(args.keep, exist_ok=True)
    # The storm's own root: random lower-case name, 0700.
    tmp_root = os.path.join(tempfile.gettempdir(), "seedsim-storm-" + secrets.token_hex(8))
    os.mkdir(tmp_root, 0o700)
    counts = {}
    bad = 0
    codes = {}
    start = time.monotonic()
    done = 0
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs)
    try:
        futures = [pool.submit(run_case, args, i, scenes, benches, tmp_root) for i in range(args.cases)]
        if True:
            for fut in concurrent.futures.as_completed(futures):
                index, kind, rc, problems, last, wall = fut.result()
                done += 1
                if done % 100 == 0:
                    print("storm: %d cases done, %d bad, %.0f s" % (done, bad, time.monotonic() - start), flush=True)
                counts[kind] = counts.get(kind, 0) + 1
                codes[str(rc)] = codes.get(str(rc), 0) + 1
                if problems:
                    bad += 1
                    print("storm: case %d (%s): %s; %s" % (index, kind, "; ".join(problems), " ".join(last)[:300]),
                          flush=True)
    except KeyboardInterrupt:  # the summary of the cases done so far
        print("storm: interrupted", flush=True)
        for f in futures:
            f.cancel()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        shutil.rmtree(tmp_root, ignore_errors=True)
    summary = ", ".join("%s %d" % kv for kv in sorted(counts.items()))
    print("storm: %d cases (%s) in %.0f s, seed %d; exit codes: %s; %d bad (crashes, exit 1, timeouts, files "
          "outside the out dir)" % (done, summary, time.monotonic() - start, args.seed,
                                    ", ".join("%s: %d" % kv for kv in sorted(codes.items())), bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
