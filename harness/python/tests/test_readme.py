"""The README's Python example runs as written."""

import pathlib
import textwrap

README = pathlib.Path(__file__).resolve().parents[3] / "README.md"


def python_example():
    lines = README.read_text().splitlines()
    start = next(i for i, l in enumerate(lines) if l.startswith("<!-- python-example"))
    block = []
    for line in lines[start + 1:]:
        if line.strip() and not line.startswith("    "):
            break
        block.append(line)
    return textwrap.dedent("\n".join(block)).strip()


def test_the_readme_example_runs(capsys):
    code = python_example()
    assert "gym.make" in code and len(code.splitlines()) <= 12
    exec(compile(code, "README.md", "exec"), {})
    printed = capsys.readouterr().out.split()
    assert printed[0] == "True", "the README's example solves its episode"
