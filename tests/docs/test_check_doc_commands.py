#!/usr/bin/env python3
"""The docs checker (check_doc_commands.py) on small markdown files of its own: a right figure
passes; a wrong figure, a wrong exit code, a figure the prose does not quote, an unannotated
block and a stale output excerpt fail, naming the doc file, the line and the figure.
Environment: SDFKIT_BINARY, SDFKIT_SOURCE_DIR."""
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
CHECKER = os.path.join(HERE, "check_doc_commands.py")
BINARY = os.environ["SDFKIT_BINARY"]
SOURCE = os.environ["SDFKIT_SOURCE_DIR"]

# `sdfkit info` of blob.json: cheap, and its figures are fixed by the scene.
INFO = "sdfkit info data/scenes/blob.json --json"


class Checker(unittest.TestCase):
    def run_doc(self, markdown):
        with tempfile.TemporaryDirectory() as tmp:
            doc = os.path.join(tmp, "example.md")
            with open(doc, "w", encoding="utf-8") as f:
                f.write(markdown)
            p = subprocess.run([sys.executable, CHECKER, "--binary", BINARY, "--source", SOURCE, "--doc", doc],
                               capture_output=True, text=True)
            return p.returncode, p.stdout, p.stderr, doc

    def info_figure(self):
        """The node count of blob.json as `sdfkit info --json` prints it (measured, not assumed)."""
        import json
        p = subprocess.run([BINARY, "info", os.path.join(SOURCE, "data/scenes/blob.json"), "--json"],
                           capture_output=True, text=True, check=True)
        return json.loads(p.stdout)["nodes"]

    def test_a_right_figure_passes(self):
        n = self.info_figure()
        rc, out, err, _ = self.run_doc(f"# T\n\nThe blob has {n} nodes.\n\n```sh\n{INFO}\n```\n"
                                       f"<!-- doc-check: json:nodes={n} -->\n")
        self.assertEqual(rc, 0, out + err)
        self.assertIn("1 commands run (2 checks), 0 skipped, 0 failed", out)

    def test_a_wrong_figure_fails_naming_the_file_line_and_figure(self):
        n = self.info_figure() + 1
        rc, out, err, doc = self.run_doc(f"# T\n\nThe blob has {n} nodes.\n\n```sh\n{INFO}\n```\n"
                                         f"<!-- doc-check: json:nodes={n} -->\n")
        self.assertEqual(rc, 1, out + err)
        self.assertIn(f"{doc}:6: {INFO}: json:nodes {n} ±0.5: measured {n - 1}", err)

    def test_a_figure_off_by_more_than_its_tolerance_fails_and_within_it_passes(self):
        n = self.info_figure()
        for quoted, tol, rc_expected in ((n + 2, "±1", 1), (n + 1, "±1", 0), (n * 2, "±40%", 1), (n * 1.2, "±40%", 0)):
            q = f"{quoted:g}"
            rc, out, err, _ = self.run_doc(f"# T\n\nAbout {q} nodes.\n\n```sh\n{INFO}\n```\n"
                                           f"<!-- doc-check: json:nodes={q}{tol} -->\n")
            self.assertEqual(rc, rc_expected, f"{q}{tol}: {out}{err}")

    def test_listing_fails_when_fewer_commands_would_run_than_required(self):
        """docs_commands.count: --list with --min-commands counts the blocks that would run."""
        with tempfile.TemporaryDirectory() as tmp:
            doc = os.path.join(tmp, "example.md")
            with open(doc, "w", encoding="utf-8") as f:
                f.write(f"# T\n\n```sh\n{INFO}\n```\n<!-- doc-check: exit=0 -->\n")
            base = [sys.executable, CHECKER, "--binary", BINARY, "--source", SOURCE, "--doc", doc, "--list"]
            ok = subprocess.run(base + ["--min-commands", "1"], capture_output=True, text=True)
            self.assertEqual(ok.returncode, 0, ok.stdout + ok.stderr)
            few = subprocess.run(base + ["--min-commands", "2"], capture_output=True, text=True)
            self.assertEqual(few.returncode, 1, few.stdout + few.stderr)
            self.assertIn("doc-check: only 1 commands to run, expected at least 2", few.stderr)

    def test_a_wrong_exit_code_fails(self):
        rc, out, err, doc = self.run_doc("# T\n\n```sh\nsdfkit info data/scenes/no-such.json\n```\n"
                                         "<!-- doc-check: exit=0 -->\n")
        self.assertEqual(rc, 1, out + err)
        self.assertIn(f"{doc}:4: sdfkit info data/scenes/no-such.json: exit=0: measured exit 2", err)
        rc, out, err, _ = self.run_doc("# T\n\n```sh\nsdfkit info data/scenes/no-such.json\n```\n"
                                       "<!-- doc-check: exit=2 stderr~=\"no-such.json\" -->\n")
        self.assertEqual(rc, 0, out + err)

    def test_a_figure_that_the_prose_does_not_quote_is_refused(self):
        n = self.info_figure()
        rc, out, err, doc = self.run_doc(f"# T\n\nThe blob.\n\n```sh\n{INFO}\n```\n<!-- doc-check: json:nodes={n} -->\n")
        self.assertEqual(rc, 2, out + err)
        self.assertIn(f"{doc}:8: the figure {n} is not quoted", err)

    def test_a_block_without_annotation_is_refused(self):
        rc, out, err, doc = self.run_doc(f"# T\n\n```sh\n{INFO}\n```\n\nText.\n\n```\nsdfkit mesh x.json -o x.glb\n```\n"
                                         "<!-- doc-check: skip reason=\"an example\" -->\n")
        self.assertEqual(rc, 2, out + err)
        self.assertIn(f"{doc}:3: command block without a doc-check comment", err)
        self.assertNotIn(f"{doc}:10:", err)  # the second block has its comment

    def test_a_stale_output_excerpt_fails(self):
        n = self.info_figure()
        good = f'"nodes": {n}'
        rc, out, err, _ = self.run_doc(f"# T\n\n```sh\n{INFO}\n```\n\n```\n{good},\n```\n<!-- doc-check: output=below -->\n")
        self.assertEqual(rc, 0, out + err)
        rc, out, err, doc = self.run_doc(f"# T\n\n```sh\n{INFO}\n```\n\n```\n\"nodes\": {n + 3},\n```\n"
                                         "<!-- doc-check: output=below -->\n")
        self.assertEqual(rc, 1, out + err)
        self.assertIn(f"{doc}:4: {INFO}: output lines 8-8: measured line 8", err)
        self.assertIn(f"the output has {n}", err)

    def test_a_synopsis_option_that_help_does_not_list_fails(self):
        rc, out, err, doc = self.run_doc("# T\n\n```\nsdfkit mesh SCENE -o OUT.glb [--resolution N]\n"
                                         "    [--no-such-option]\n```\n<!-- doc-check: synopsis -->\n")
        self.assertEqual(rc, 1, out + err)
        self.assertIn(f"{doc}:4: sdfkit mesh SCENE -o OUT.glb [--resolution N] [--no-such-option]: "
                      "--no-such-option in --help: measured not listed", err)

    def test_commands_run_in_a_folder_of_their_own(self):
        # A file written by one block is not there for the next; data/ is a copy.
        rc, out, err, _ = self.run_doc("# T\n\n```sh\necho x > mark.txt\n```\n<!-- doc-check: file:mark.txt -->\n\n"
                                       "```sh\ntest ! -e mark.txt && test -f data/scenes/blob.json && test ! -L data\n```\n"
                                       "<!-- doc-check: exit=0 -->\n")
        self.assertEqual(rc, 0, out + err)


if __name__ == "__main__":
    unittest.main()
