#!/usr/bin/env python3
"""Docs that cannot drift: every command example of README.md and docs/*.md is run and the
figures the docs quote are compared with what the command prints.

A command block is a fenced block tagged sh, bash, shell or console, or an untagged block with a
line that starts with `sdfkit WORD` (or `$ sdfkit`, `build/apps/sdfkit`, `scripts/X.sh`,
`mpirun`). Every command block needs an annotation: an HTML comment after it (before the next
command block), either

    <!-- doc-check: CLAUSES -->                  checks of the block's last command
    <!-- doc-check
    1: CLAUSES                                   checks of the block's first command
    3: skip reason="..."                         not run (the others still are)
    -->
    <!-- doc-check: skip reason="..." -->        the whole block is not run

The block's commands run one after the other, as written (bash -o pipefail), in a fresh
temporary folder that holds a copy of data/, `build/apps/sdfkit` and `sdfkit` on the PATH (the
binary under test). A command without clauses must exit 0. Clauses (docs/testing.md):

    exit=N                              the exit code (default 0)
    json:PATH=VALUE[±TOL]               stdout parsed as JSON (or a stream of JSON values, as jq
                                        prints them: PATH then starts with [i]); PATH a.b[0].c;
                                        also <, <=, >, >= instead of =
    stdout:"REGEX"=VALUE[±TOL]          the first group of REGEX's first match (stderr:, out:, and
                                        file:PATH:"REGEX" in a file the command wrote)
    stdout~="TEXT"  stdout!~="TEXT"     TEXT is (is not) in stdout (stderr~, out~: both streams)
    file:PATH  !file:PATH               the command wrote PATH (not empty); PATH does not exist
    size:PATH=VALUE[±TOL]               the size of PATH in bytes (also <, <=, >, >=)
    output=below                        the fenced block between this block and the comment is an
                                        excerpt of the command's output (stdout and stderr): its
                                        lines, in order, with equal numbers (or within tol=X[%])
    output=shown                        the same for the lines after the command in a `$ ` transcript
    output-of="CMD"                     the fenced block just above is CMD's output (the comment
                                        then annotates that block, which is not run)
    requires="GLOB"                     run only when GLOB matches in the command's folder (e.g. the
                                        Python module under build/python), else report a skip
    synopsis                            a usage line: not run; every --option in it must be one
                                        that `sdfkit COMMAND --help` lists

VALUE is a number as the docs write it (commas allowed), true, false, null or "text". Without
±TOL a number means what it says to its last digit (0.085 is [0.0845, 0.0855]); ±TOL is absolute
or, with %, relative. Every number compared must also appear, as written, in the docs between the
section heading above the block and the annotation, so the prose is what is tested.

Exit status 0 when every check held, 1 otherwise (each failure names the doc, its line, the
command and the figure), 2 for a bad annotation or usage.
"""
import argparse
import glob
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

COMMAND_LANGS = {"sh", "bash", "shell", "console"}
CMD_LINE = re.compile(r"^\s*(\$\s+)?((build/apps/)?sdfkit\s+[a-z-]|(\./)?scripts/\S+\.sh\b|mpirun\s)")
FENCE = re.compile(r"^(\s*)```(\S*)\s*$")
HEADING = re.compile(r"^#{1,6}\s")
ANNOT_START = re.compile(r"^\s*<!--\s*doc-check\b")


class DocError(Exception):
    """A bad annotation or an unannotated block (exit 2 / failure)."""


class Block:
    def __init__(self, doc, line, lang, lines, heading_line):
        self.doc = doc              # path relative to the source folder
        self.line = line            # 1-based line of the opening fence
        self.lang = lang
        self.lines = lines          # (line number, text) of the block's content
        self.heading_line = heading_line
        self.annotation = None      # (line number, text) of the doc-check comment
        self.commands = []          # (line number, command text)
        self.output_of = False      # the block is a command's output (output-of="CMD")
        self.below = None           # the fenced block between this one and its annotation

    def where(self, line=None):
        return f"{self.doc}:{line or self.line}"


def parse_commands(block):
    """The block's commands: `$ ` lines when it has any (a transcript), else every line that is
    not a comment, joined across `\\`, `|`, `&&` ends and for/while ... done."""
    prompt = [(n, t) for n, t in block.lines if t.lstrip().startswith("$ ")]
    if prompt:
        return [(n, t.lstrip()[2:].strip()) for n, t in prompt]
    cmds, cur, start, depth = [], [], None, 0
    for n, t in block.lines:
        s = t.strip()
        if not cur and (not s or s.startswith("#")):
            continue
        if not cur:
            start = n
        cur.append(t.rstrip())
        words = re.findall(r"[A-Za-z_]+", re.sub(r"#.*", "", s))
        depth += sum(w in ("for", "while", "until") for w in words) - words.count("done")
        if depth > 0 or re.search(r"(\\|\||&&)\s*$", re.sub(r"\s+#.*$", "", s)):
            continue
        cmds.append((start, "\n".join(cur)))
        cur, depth = [], 0
    if cur:
        cmds.append((start, "\n".join(cur)))
    return cmds


def scan(doc_path, rel):
    """Command blocks of one markdown file, with their annotations."""
    with open(doc_path, encoding="utf-8") as f:
        text = f.read().split("\n")
    blocks, fenced = [], []  # command blocks; every fenced block (Block objects)
    i, heading = 0, 1
    while i < len(text):
        t = text[i]
        m = FENCE.match(t)
        if m:
            lang, start, body = m.group(2).lower(), i + 1, []
            i += 1
            while i < len(text) and not re.match(r"^\s*```\s*$", text[i]):
                body.append((i + 1, text[i]))
                i += 1
            b = Block(rel, start, lang, body, heading)
            fenced.append(b)
            if lang in COMMAND_LANGS or (lang == "" and any(CMD_LINE.match(x) for _, x in body)):
                b.commands = parse_commands(b)
                blocks.append(b)
            i += 1
            continue
        if HEADING.match(t):
            heading = i + 1
        if ANNOT_START.match(t):
            start, chunk = i + 1, [t]
            while "-->" not in text[i]:
                i += 1
                if i >= len(text):
                    raise DocError(f"{rel}:{start}: doc-check comment without -->")
                chunk.append(text[i])
            body = "\n".join(chunk)
            if re.search(r"\boutput-of=", body):
                # The fenced block just above is the output of the command the comment names.
                if not fenced:
                    raise DocError(f"{rel}:{start}: output-of= without a fenced block above")
                b = fenced[-1]
                if b in blocks:
                    b.commands = []
                else:
                    blocks.append(b)
                b.output_of = True
            else:
                if not blocks:
                    raise DocError(f"{rel}:{start}: doc-check comment before any command block")
                b = blocks[-1]
                # a fenced block between the command block and the comment: its output (output=below)
                b.below = fenced[-1] if fenced[-1] is not b else None
            if b.annotation is not None:
                raise DocError(f"{rel}:{start}: second doc-check comment for the block at line {b.line}")
            b.annotation = (start, body)
        i += 1
    return blocks, text


# --- annotations -------------------------------------------------------------------------

NUM = r"[-+]?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?:[eE][-+]?\d+)?"
TOL = r"(?:(?:±|\+-)(\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)(%?))?"


def parse_value(s, where):
    """(kind, value, literal, tolerance, relative)"""
    m = re.fullmatch(f"({NUM}){TOL}", s)
    if m:
        lit = m.group(1)
        v = float(lit.replace(",", ""))
        if m.group(2) is not None:
            tol, rel = float(m.group(2)), m.group(3) == "%"
        else:  # the quoted digits: half a unit of the last one
            digits = lit.replace(",", "").lower().split("e")[0]
            exp = int(lit.lower().split("e")[1]) if "e" in lit.lower() else 0
            dec = len(digits.split(".")[1]) if "." in digits else 0
            tol, rel = 0.5 * 10.0 ** (exp - dec), False
        return ("num", v, lit, tol, rel)
    if s in ("true", "false", "null"):
        return ("lit", {"true": True, "false": False, "null": None}[s], s, 0, False)
    if len(s) >= 2 and s[0] == s[-1] == '"':
        return ("lit", s[1:-1], s, 0, False)
    raise DocError(f"{where}: cannot read the value {s!r} (a number, true, false, null or \"text\")")


def tokenize(text, where):
    """Words split at blanks outside double quotes (kept in the word; \\" is a quote inside)."""
    words, cur, quoted, i = [], "", False, 0
    while i < len(text):
        ch = text[i]
        if quoted and ch == "\\" and i + 1 < len(text) and text[i + 1] == '"':
            cur += '\\"'
            i += 2
            continue
        if ch == '"':
            quoted = not quoted
        if ch.isspace() and not quoted:
            if cur:
                words.append(cur)
            cur = ""
        else:
            cur += ch
        i += 1
    if quoted:
        raise DocError(f"{where}: unbalanced double quote")
    if cur:
        words.append(cur)
    return words


def unquote(s):
    return s[1:-1].replace('\\"', '"') if len(s) >= 2 and s[0] == s[-1] == '"' else s


def parse_clauses(text, where):
    """One command's clauses -> dict with exit, skip, checks."""
    spec = {"exit": 0, "skip": None, "checks": [], "synopsis": False, "output": None, "tol": None, "requires": None}
    for w in tokenize(text, where):
        if w == "skip":
            spec["skip"] = spec["skip"] or ""
            continue
        m = re.fullmatch(r'requires=(".*")', w)
        if m:
            spec["requires"] = unquote(m.group(1))
            continue
        if w == "output=shown":
            spec["output"] = "shown"
            continue
        m = re.fullmatch(r"!file:(\S+)", w)
        if m:
            spec["checks"].append(("nofile", m.group(1)))
            continue
        if w == "output=below":
            spec["output"] = "below"
            continue
        m = re.fullmatch(r'output-of=(".*")', w)
        if m:
            spec["output"] = "self"
            spec["output_of"] = unquote(m.group(1))
            continue
        m = re.fullmatch(r"tol=(\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)(%?)", w)
        if m:
            spec["tol"] = (float(m.group(1)), m.group(2) == "%")
            continue
        if w == "synopsis":
            spec["synopsis"] = True
            continue
        m = re.fullmatch(r'reason=(".*")', w)
        if m:
            spec["skip"] = unquote(m.group(1))
            continue
        m = re.fullmatch(r"exit=(\d+)", w)
        if m:
            spec["exit"] = int(m.group(1))
            continue
        m = re.fullmatch(r'(stdout|stderr|out)(!?)~=(".*")', w)
        if m:
            spec["checks"].append(("contains", m.group(1), m.group(2) == "!", unquote(m.group(3))))
            continue
        m = re.fullmatch(r'(stdout|stderr|out|file:[^:"]+):(".*")(<=|>=|=|<|>)(.*)', w)
        if m:
            rx = unquote(m.group(2))
            try:
                re.compile(rx)
            except re.error as e:
                raise DocError(f"{where}: bad regular expression {rx!r}: {e}")
            spec["checks"].append(("regex", m.group(1), rx, m.group(3), parse_value(m.group(4), where)))
            continue
        m = re.fullmatch(r"json:([^<>=]+)(<=|>=|=|<|>)(.*)", w)
        if m:
            spec["checks"].append(("json", m.group(1), m.group(2), parse_value(m.group(3), where)))
            continue
        m = re.fullmatch(r"size:([^<>=]+)(<=|>=|=|<|>)(.*)", w)
        if m:
            spec["checks"].append(("size", m.group(1), m.group(2), parse_value(m.group(3), where)))
            continue
        m = re.fullmatch(r"file:(\S+)", w)
        if m:
            spec["checks"].append(("file", m.group(1)))
            continue
        raise DocError(f"{where}: unknown doc-check clause {w!r}")
    if spec["skip"] == "":
        raise DocError(f"{where}: skip needs reason=\"...\"")
    return spec


def parse_annotation(block):
    """-> {command index (0-based): spec}, and a whole-block skip reason or None."""
    if block.annotation is None:
        raise DocError(f"{block.where()}: command block without a doc-check comment "
                       f"(add <!-- doc-check: ... --> or <!-- doc-check: skip reason=\"...\" --> after it)")
    line, text = block.annotation
    where = f"{block.doc}:{line}"
    body = re.sub(r"^\s*<!--\s*doc-check", "", text, count=1)
    body = body[: body.rindex("-->")]
    specs = {}
    if block.output_of:
        if not body.lstrip().startswith(":"):
            raise DocError(f"{where}: output-of= takes the one-line form <!-- doc-check: output-of=\"CMD\" ... -->")
        spec = parse_clauses(body.lstrip()[1:].strip(), where)
        block.commands = [(line, spec["output_of"])]
        spec["output_lines"] = block.lines
        return {0: spec}, None
    if body.lstrip().startswith(":"):
        spec = parse_clauses(body.lstrip()[1:].strip(), where)
        if spec["skip"] is not None and not spec["checks"]:
            return {}, spec["skip"]
        if spec["synopsis"]:  # a synopsis: every command of the block, continuation lines joined
            cmds = []
            for n, t in block.lines:
                if CMD_LINE.match(t) or not cmds:
                    cmds.append((n, t.strip()))
                elif t.strip():
                    cmds[-1] = (cmds[-1][0], cmds[-1][1] + " " + t.strip())
            block.commands = cmds
            specs = {i: spec for i in range(len(block.commands))}
        else:
            specs[len(block.commands) - 1] = spec
    else:
        for k, ln in enumerate(body.split("\n")):
            if not ln.strip():
                continue
            m = re.fullmatch(r"\s*(\d+)\s*:(.*)", ln)
            if not m:
                raise DocError(f"{block.doc}:{line + k}: expected 'N: clauses' (N counts the block's commands from 1)")
            idx = int(m.group(1)) - 1
            if not 0 <= idx < len(block.commands):
                raise DocError(f"{block.doc}:{line + k}: the block has {len(block.commands)} commands, not {idx + 1}")
            specs[idx] = parse_clauses(m.group(2), f"{block.doc}:{line + k}")
    if not block.commands:
        raise DocError(f"{block.where()}: the block has no command")
    for idx, spec in specs.items():
        if spec["output"] == "below":
            if block.below is None:
                raise DocError(f"{where}: output=below, but no fenced block between the commands and the comment")
            spec["output_lines"] = block.below.lines
        elif spec["output"] == "shown":
            # a transcript: the lines after the command's `$ ` line, up to the next one
            line0 = block.commands[idx][0]
            shown = []
            for n, t in block.lines:
                if n <= line0:
                    continue
                if t.lstrip().startswith("$ "):
                    break
                shown.append((n, t))
            if not shown:
                raise DocError(f"{where}: output=shown, but no output lines after the command at line {line0}")
            spec["output_lines"] = shown
        elif spec["output"] == "self":
            raise DocError(f"{where}: output-of= must follow the output block it describes, without a command block")
    return specs, None


def check_quoted(block, doc_text, specs):
    """Every number compared must appear, as written, in the section up to the annotation."""
    ctx = "\n".join(doc_text[block.heading_line - 1: block.annotation[0] - 1])
    ctx_plain = ctx.replace(",", "")
    for idx, spec in specs.items():
        for c in spec["checks"]:
            val = c[-1] if c[0] in ("regex", "json", "size") else None
            if val and val[0] == "num":
                lit = val[2].lstrip("+")
                pat = r"(?<![\d.])" + re.escape(lit) + r"(?![\d])"
                if not re.search(pat, ctx) and not re.search(pat, ctx_plain):
                    raise DocError(f"{block.doc}:{block.annotation[0]}: the figure {lit} is not quoted in the docs "
                                   f"between line {block.heading_line} and the annotation")


# --- running -----------------------------------------------------------------------------

def json_path(doc, path):
    for part in re.findall(r"\[(\d+)\]|([^.\[\]]+)", path):
        if part[0]:
            doc = doc[int(part[0])]
        else:
            if not isinstance(doc, dict) or part[1] not in doc:
                raise KeyError(path)
            doc = doc[part[1]]
    return doc


def parse_json_stream(s):
    try:
        return json.loads(s)
    except ValueError:
        pass
    dec, i, out = json.JSONDecoder(), 0, []
    while True:
        while i < len(s) and s[i].isspace():
            i += 1
        if i >= len(s):
            return out
        v, i = dec.raw_decode(s, i)
        out.append(v)


def compare(actual, op, val):
    kind, v, lit, tol, rel = val
    if kind == "lit":
        return actual == v and type(actual) is type(v), f"{actual!r}"
    if isinstance(actual, bool) or not isinstance(actual, (int, float)):
        return False, f"{actual!r} (not a number)"
    t = tol * abs(v) / 100.0 if rel else tol
    ok = {"=": abs(actual - v) <= t + 1e-12 * abs(v), "<": actual < v, "<=": actual <= v,
          ">": actual > v, ">=": actual >= v}[op]
    return ok, (f"{actual:,.0f}" if float(actual).is_integer() and abs(actual) < 1e15 else f"{actual:.6g}")


def describe(val, op):
    kind, v, lit, tol, rel = val
    if kind == "num" and op == "=":
        return f"{lit} ±{tol:g}{'%' if rel else ''}"
    return f"{op} {lit}" if op != "=" else lit


OUT_NUM = re.compile(r"(?<![\w.])[-+]?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w])")


def skeleton(line):
    """(text with numbers as #, the numbers as written), whitespace normalized."""
    line = " ".join(line.split())
    return OUT_NUM.sub("#", line), OUT_NUM.findall(line)


def numbers_match(doc_nums, out_nums, tol):
    for d, o in zip(doc_nums, out_nums):
        if tol is None:
            if d != o:
                return False
            continue
        dv, ov = float(d.replace(",", "")), float(o.replace(",", ""))
        t = tol[0] * abs(dv) / 100.0 if tol[1] else tol[0]
        if abs(dv - ov) > t + 1e-12 * abs(dv):
            return False
    return True


def compare_output(doc_lines, text, tol):
    """Every line of the doc's output block is, in order, a line of the command's output (its
    numbers equal, or within tol); lines "..." and blank lines are skipped. -> (ok, detail)"""
    out = [skeleton(l) for l in text.split("\n") if l.strip()]
    pos = 0
    for n, dl in doc_lines:
        if not dl.strip() or dl.strip() in ("...", "…"):
            continue
        sk, nums = skeleton(dl)
        for j in range(pos, len(out)):
            if out[j][0] == sk and numbers_match(nums, out[j][1], tol):
                pos = j + 1
                break
        else:
            near = [o for o in out if o[0] == sk]
            got = ("; the output has " + " ".join(near[0][1])) if near else "; no output line of that form"
            return False, f"line {n} ({' '.join(dl.split())[:90]}) not in the output{got}"
    return True, f"{len(doc_lines)} lines match"


def run_checks(spec, res, cwd):
    """-> list of (description, ok, detail)"""
    out = []
    streams = {"stdout": res["stdout"], "stderr": res["stderr"], "out": res["stdout"] + res["stderr"]}
    out.append((f"exit={spec['exit']}", res["rc"] == spec["exit"], f"exit {res['rc']}"))
    if spec.get("output_lines") is not None:
        ok, detail = compare_output(spec["output_lines"], res["stdout"] + "\n" + res["stderr"], spec["tol"])
        lines = spec["output_lines"]
        tol = "" if spec["tol"] is None else f" (numbers ±{spec['tol'][0]:g}{'%' if spec['tol'][1] else ''})"
        out.append((f"output lines {lines[0][0]}-{lines[-1][0]}{tol}", ok, detail))
    for c in spec["checks"]:
        if c[0] == "contains":
            _, stream, neg, txt = c
            found = txt in streams[stream]
            out.append((f"{stream}{'!' if neg else ''}~=\"{txt}\"", found != neg,
                        "found" if found else "not found"))
        elif c[0] == "regex":
            _, stream, rx, op, val = c
            if stream.startswith("file:"):
                try:
                    with open(os.path.join(cwd, stream[5:]), encoding="utf-8", errors="replace") as f:
                        streams[stream] = f.read()
                except OSError:
                    streams[stream] = ""
            m = re.search(rx, streams[stream], re.M)
            if not m:
                out.append((f"{stream}:\"{rx}\" {describe(val, op)}", False, "no match"))
                continue
            g = m.group(1) if m.groups() else m.group(0)
            try:
                actual = float(g.replace(",", "")) if val[0] == "num" else g
            except ValueError:
                actual = g
            ok, detail = compare(actual, op, val)
            out.append((f"{stream}:\"{rx}\" {describe(val, op)}", ok, detail))
        elif c[0] == "json":
            _, path, op, val = c
            try:
                actual = json_path(parse_json_stream(res["stdout"]), path)
                ok, detail = compare(actual, op, val)
            except (ValueError, KeyError, IndexError, TypeError) as e:
                ok, detail = False, f"no such value in stdout ({type(e).__name__})"
            out.append((f"json:{path} {describe(val, op)}", ok, detail))
        elif c[0] == "size":
            _, path, op, val = c
            p = os.path.join(cwd, path)
            if os.path.isfile(p):
                ok, detail = compare(os.path.getsize(p), op, val)
            else:
                ok, detail = False, "no such file"
            out.append((f"size:{path} {describe(val, op)}", ok, detail))
        elif c[0] == "nofile":
            ok = not os.path.exists(os.path.join(cwd, c[1]))
            out.append((f"!file:{c[1]}", ok, "not written" if ok else "written"))
        elif c[0] == "file":
            p = os.path.join(cwd, c[1])
            ok = os.path.isfile(p) and os.path.getsize(p) > 0
            out.append((f"file:{c[1]}", ok, "written" if ok else "missing or empty"))
    return out


def check_synopsis(block, line, cmd, spec, cwd, env, timeout):
    """A synopsis line (placeholders, [optional] parts): not run; every --option it names must
    be one that `sdfkit COMMAND --help` lists."""
    t0 = time.monotonic()
    words = re.sub(r"^\$\s+", "", cmd.split("#")[0]).split()
    sub = words[1] if len(words) > 1 and words[0].endswith("sdfkit") else None
    results = []
    if sub is None or not re.fullmatch(r"[a-z-]+", sub):
        results.append(("synopsis of a command", False, f"no sdfkit COMMAND in {cmd!r}"))
    else:
        p = subprocess.run(["bash", "-c", f"sdfkit {sub} --help"], cwd=cwd, env=env, capture_output=True,
                           text=True, errors="replace", timeout=timeout)
        results.append((f"sdfkit {sub} --help", p.returncode == 0, f"exit {p.returncode}"))
        helptext = p.stdout
        for opt in sorted(set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*|-[a-zA-Z])\b", cmd.split("#")[0]))):
            found = re.search(r"(?<![\w-])" + re.escape(opt) + r"(?![\w-])", helptext) is not None
            results.append((f"{opt} in --help", found, "listed" if found else "not listed"))
    ok = all(r[1] for r in results)
    return (block.where(line), cmd, "ok" if ok else "FAIL", "", time.monotonic() - t0, results,
            {"rc": 0, "stdout": "", "stderr": ""})


def make_folder(tmp, source, binary, build):
    shutil.copytree(os.path.join(source, "data"), os.path.join(tmp, "data"), symlinks=True)
    if build and os.path.isdir(os.path.join(build, "python")):  # PYTHONPATH=build/python
        os.makedirs(os.path.join(tmp, "build"), exist_ok=True)
        os.symlink(os.path.join(build, "python"), os.path.join(tmp, "build", "python"))
    bindir = os.path.join(tmp, ".doc-check-bin")
    for d in (bindir, os.path.join(tmp, "build", "apps")):
        os.makedirs(d, exist_ok=True)
        w = os.path.join(d, "sdfkit")
        with open(w, "w") as f:
            f.write(f"#!/bin/sh\nexec {shlex.quote(binary)} \"$@\"\n")
        os.chmod(w, 0o755)
    return bindir


def run_block(block, specs, source, binary, build, timeout):
    rows = []
    with tempfile.TemporaryDirectory(prefix="doc-check-") as tmp:
        bindir = make_folder(tmp, source, binary, build)
        env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""), PYTHONDONTWRITEBYTECODE="1")
        for idx, (line, cmd) in enumerate(block.commands):
            spec = specs.get(idx) or parse_clauses("", block.where(line))
            if spec["skip"] is not None:
                rows.append((block.where(line), cmd, "skip", spec["skip"], 0.0, []))
                continue
            if spec["requires"] and not glob.glob(os.path.join(tmp, spec["requires"])):
                rows.append((block.where(line), cmd, "skip", f"{spec['requires']} is not there (requires=)", 0.0, []))
                continue
            t0 = time.monotonic()
            if spec["synopsis"]:
                rows.append(check_synopsis(block, line, cmd, spec, tmp, env, timeout))
                continue
            try:
                p = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], cwd=tmp, env=env,
                                   stdin=subprocess.DEVNULL, capture_output=True, text=True,
                                   errors="replace", timeout=timeout)
                res = {"rc": p.returncode, "stdout": p.stdout, "stderr": p.stderr}
            except subprocess.TimeoutExpired:
                res = {"rc": "timeout", "stdout": "", "stderr": f"timed out after {timeout} s"}
            dt = time.monotonic() - t0
            results = run_checks(spec, res, tmp)
            ok = all(r[1] for r in results)
            rows.append((block.where(line), cmd, "ok" if ok else "FAIL", "", dt, results, res))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--binary", required=True, help="the sdfkit to run")
    ap.add_argument("--source", required=True, help="the source folder (README.md, docs/, data/)")
    ap.add_argument("--doc", action="append", help="markdown files to check, relative to --source "
                    "or absolute (default: README.md and docs/*.md)")
    ap.add_argument("--build", help="the build folder: its python/ is build/python in the command's folder")
    ap.add_argument("--timeout", type=float, default=300, help="seconds per command")
    ap.add_argument("--list", action="store_true", help="only parse and list the commands")
    ap.add_argument("--min-commands", type=int, default=0,
                    help="fail when fewer commands than this ran (a scanner that finds nothing passes nothing)")
    a = ap.parse_args(argv)
    binary = os.path.abspath(a.binary)
    source = os.path.abspath(a.source)
    build = os.path.abspath(a.build) if a.build else None
    docs = a.doc or ["README.md"] + sorted(os.path.relpath(p, source) for p in glob.glob(os.path.join(source, "docs", "*.md")))

    plan, problems = [], []
    for d in docs:
        path = d if os.path.isabs(d) else os.path.join(source, d)
        rel = os.path.relpath(path, source) if not os.path.isabs(d) else d
        try:
            blocks, text = scan(path, rel)
        except DocError as e:
            problems.append(str(e))
            continue
        for b in blocks:
            try:
                specs, skip = parse_annotation(b)
                if skip is None:
                    check_quoted(b, text, specs)
                plan.append((b, specs, skip))
            except (DocError, re.error) as e:
                problems.append(str(e))
    if problems:
        for p in problems:
            print(f"doc-check: {p}", file=sys.stderr)
        return 2

    t_all = time.monotonic()
    rows, failures = [], []
    for b, specs, skip in plan:
        if skip is not None:
            for line, cmd in b.commands:
                rows.append((b.where(line), cmd, "skip", skip, 0.0, []))
            continue
        if a.list:
            for line, cmd in b.commands:
                rows.append((b.where(line), cmd, "run", "", 0.0, []))
            continue
        for r in run_block(b, specs, source, binary, build, a.timeout):
            rows.append(r)
            if r[2] == "FAIL":
                failures.append(r)

    def short(cmd, n=78):
        c = " ".join(cmd.split())
        return c if len(c) <= n else c[: n - 1] + "…"

    print(f"{'where':<24} {'result':<6} {'s':>6}  command / checks")
    for r in rows:
        where, cmd, status, reason, dt, results = r[:6]
        print(f"{where:<24} {status:<6} {dt:6.2f}  {short(cmd)}")
        if status == "skip":
            print(f"{'':<38}skip: {reason}")
        for desc, ok, detail in results:
            print(f"{'':<38}{'ok  ' if ok else 'FAIL'} {desc}: {detail}")
    if a.list:
        n_to_run = sum(r[2] == 'run' for r in rows)
        print(f"\n{n_to_run} commands to run, {sum(r[2] == 'skip' for r in rows)} skipped")
        if n_to_run < a.min_commands:
            print(f"doc-check: only {n_to_run} commands to run, expected at least {a.min_commands}", file=sys.stderr)
            return 1
        return 0
    n_run = sum(r[2] in ("ok", "FAIL") for r in rows)
    n_checks = sum(len(r[5]) for r in rows)
    n_skip = sum(r[2] == "skip" for r in rows)
    print(f"\n{n_run} commands run ({n_checks} checks), {n_skip} skipped, {len(failures)} failed, "
          f"{time.monotonic() - t_all:.1f} s")
    for r in failures:
        where, cmd, _, _, _, results, res = r
        for desc, ok, detail in results:
            if not ok:
                print(f"{where}: {short(cmd, 200)}: {desc}: measured {detail}", file=sys.stderr)
        tail = (res["stderr"].strip().split("\n") or [""])[-3:]
        print(f"{where}:   stderr: " + " | ".join(tail), file=sys.stderr)
    if n_run < a.min_commands:
        print(f"doc-check: only {n_run} commands ran, expected at least {a.min_commands}", file=sys.stderr)
        return 1
    return 1 if failures else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except DocError as e:
        print(f"doc-check: {e}", file=sys.stderr)
        sys.exit(2)
