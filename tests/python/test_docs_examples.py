"""Every ```python block of docs/python.md runs as written, in a folder of its own (with the
repository's data/ reachable as ./data), so the documented calls cannot drift from the module."""
import os
import re
import tempfile
import unittest

SRC = os.environ["SDFKIT_SOURCE_DIR"]
DOC = os.path.join(SRC, "docs", "python.md")


def blocks():
    with open(DOC, encoding="utf-8") as f:
        return re.findall(r"```python\n(.*?)```", f.read(), re.S)


class DocsExamples(unittest.TestCase):
    def test_the_page_has_examples(self):
        self.assertGreaterEqual(len(blocks()), 3)

    def test_every_example_runs(self):
        for i, code in enumerate(blocks()):
            with self.subTest(block=i), tempfile.TemporaryDirectory() as tmp:
                os.symlink(os.path.join(SRC, "data"), os.path.join(tmp, "data"))
                cwd = os.getcwd()
                os.chdir(tmp)
                try:
                    exec(compile(code, f"docs/python.md block {i}", "exec"), {"__name__": "__doc_example__"})
                finally:
                    os.chdir(cwd)
                written = [f for f in os.listdir(tmp) if f != "data"]
                for f in written:
                    self.assertGreater(os.path.getsize(os.path.join(tmp, f)), 0, f)


if __name__ == "__main__":
    unittest.main()
