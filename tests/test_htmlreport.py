"""index.html: one self-contained page with every figure of the folder and no external URL."""

from __future__ import annotations

import re

from mascot.cli import main
from mascot.htmlreport import markdown_html, write_index


def _check_page(folder):
    page = (folder / "index.html").read_text()
    figures = sorted(p for p in folder.rglob("*.png"))
    assert figures
    assert page.count('src="data:image/png;base64,') == len(figures)
    for path in figures:
        assert f"<figcaption>{path.relative_to(folder)}</figcaption>" in page
    assert not re.search(r"(src|href)\s*=\s*[\"']?(?!data:)[^\"'\s>]+", page), "only data URIs may be loaded"
    assert "http://" not in page and "https://" not in page
    return page


def test_markdown_tables_lists_and_escapes_render():
    text = "# Title\n\nA **bold** `x < 1` and [fig](fig.png).\n\n"
    text += "| a | b \\| c |\n|---|---|\n| 1 | 2 |\n\n- one\n  more\n- two\n"
    out = markdown_html(text)
    assert "<h1>Title</h1>" in out and "<strong>bold</strong>" in out and "<code>x &lt; 1</code>" in out
    assert "<th>b | c</th>" in out and "<td>2</td>" in out and "<li>one more</li><li>two</li>" in out
    assert "and fig.</p>" in out and "href" not in out


def test_compare_writes_a_self_contained_index(tmp_path, capsys):
    out = tmp_path / "cmp"
    command = ["compare", "--case", "case1", "--schemes", "scheme1,fixed+", "--t1", "1", "--out", str(out)]
    code = main([*command, "--no-progress"])
    assert code == 0
    page = _check_page(out)
    assert "mascot compare" in page and "Settings and versions" in page


def test_a_folder_of_figures_in_subfolders_is_embedded_whole(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for name in ("a/one.png", "a/two.png", "b/c/three.png"):
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots()
        ax.plot([0, 1])
        fig.savefig(path)
        plt.close(fig)
    write_index(tmp_path, "t", [("## A\n\ntext", tmp_path / "a")], {"k": 1})
    page = _check_page(tmp_path)
    assert page.index("a/one.png") < page.index("Other figures") < page.index("b/c/three.png")
