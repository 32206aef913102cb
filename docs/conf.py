"""The rllab3 documentation site: ``make docs`` builds it into docs/_build/html (Sphinx, MyST).

The pages are the Markdown files a reader also finds in the repository: docs/**/*.md, and the
README, experiments/README.md, benchmarks/results.md and CHANGELOG.md included as they are.
Links between them are written for the repository; :func:`site_links` points the included
files' links at the site's pages instead.
"""

import re

project = "rllab3"
author = "the rllab3 developers"
extensions = ["myst_parser"]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build"]
myst_heading_anchors = 3  # README-style links to a section: page.md#a-heading
html_theme = "furo"
html_title = "rllab3"

# repository path (as the README links it) -> the site's page
SITE_PAGES = {
    "README.md": "overview.md",
    "benchmarks/results.md": "benchmarks.md",
    "experiments/README.md": "experiments.md",
    "CHANGELOG.md": "changelog.md",
}
_LINK = re.compile(r"\]\((?:\.\./)?(" + "|".join(map(re.escape, SITE_PAGES)) + r")(#[^)]*)?\)")


_FILE = re.compile(r"\]\((benchmarks/[^)#]+\.(?:png|pdf))\)")
LISTED_RESULTS = {"results/report", "results/study_sb3/report", "results/envs/README"}
LISTED_RESULTS |= {"results/tuning/README"}


def site_links(app, relative_path, parent_docname, content):
    """An included file's links to the other included files go to their pages on the site, and
    its links to the repository's figures to the files (downloads)."""
    text = _LINK.sub(lambda m: f"]({SITE_PAGES[m[1]]}{m[2] or ''})", content[0])
    content[0] = _FILE.sub(lambda m: f"](../{m[1]})", text)


def orphan_results(app, docname, source):
    """docs/results' fragments (tables written by `python -m rllab3.report`) are reached from
    the report pages' links, not from a table of contents."""
    if docname.startswith("results/") and docname not in LISTED_RESULTS:
        source[0] = "---\norphan: true\n---\n" + source[0]


def setup(app):
    app.connect("include-read", site_links)
    app.connect("source-read", orphan_results)
