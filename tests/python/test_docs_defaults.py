"""docs/scene-format.md cannot drift from the node table: every node type has a row, and every
"`param` (default)" in a row equals the default the reader and writer use (sdfkit.node_types(),
which writes a default-constructed node of each type with the scene writer)."""
import json
import os
import re
import unittest

import sdfkit

DOC = os.path.join(os.environ["SDFKIT_SOURCE_DIR"], "docs", "scene-format.md")


def leading_value(text):
    """The JSON value at the start of a default's text: a number, an array or a quoted string."""
    text = text.strip().replace("\u2212", "-")
    if text.startswith("["):
        depth = 0
        for i, c in enumerate(text):
            depth += c == "["
            depth -= c == "]"
            if depth == 0:
                try:
                    return json.loads(text[: i + 1])
                except ValueError:
                    return None  # not a literal (e.g. [[x, y], ...])
    m = re.match(r'"[^"]*"', text)
    if m:
        return json.loads(m.group(0))
    m = re.match(r"-?\d+(\.\d+)?(e-?\d+)?", text)
    if m:
        return json.loads(m.group(0))
    for word in ("true", "false"):
        if text.startswith(word):
            return word == "true"
    return None


def rows():
    out = {}
    with open(DOC, encoding="utf-8") as f:
        lines = f.readlines()
    for line in lines:
        m = re.match(r"\| `([a-z0-9_]+)` \| (.*?) \|", line)
        if m and m.group(1) not in out:
            out[m.group(1)] = m.group(2)
    return out


class DocsDefaults(unittest.TestCase):
    def test_every_node_type_has_a_row_and_its_defaults_are_the_tables(self):
        table = rows()
        types = sdfkit.node_types()
        self.assertEqual(len(types), 54)
        checked = 0
        for name, (kind, doc, params, defaults) in types.items():
            with self.subTest(node=name):
                self.assertIn(name, table, f"docs/scene-format.md has no row for `{name}`")
                for param, text in re.findall(r"`([a-z0-9_]+)` \(([^()]*)", table[name]):
                    if param not in defaults:
                        continue
                    value = leading_value(text)
                    if value is None:
                        print(f"not a literal default: {name}.{param} ({text})")
                        continue
                    expected = defaults[param]
                    if isinstance(expected, (int, float)) and isinstance(value, (int, float)):
                        self.assertAlmostEqual(value, expected, places=9, msg=f"{name}.{param}")
                    else:
                        self.assertEqual(value, expected, f"{name}.{param}")
                    checked += 1
        # the parser must have found most of the documented defaults, or this test proves nothing
        self.assertGreaterEqual(checked, 75)


if __name__ == "__main__":
    unittest.main()
