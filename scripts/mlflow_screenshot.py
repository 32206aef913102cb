"""The MLflow screenshot in docs/tracking.md and the README: a sweep's runs, grouped by baseline.

Not part of rllab3 (it needs a browser): Debian's chromium and playwright in a venv of its own
(pip install playwright; no browser download, it drives /usr/bin/chromium). With a store made by

    python -m rllab3 -m baseline=none,constant,normalized,value seed=0,1,2 algo.episodes=1500 \
        logger=mlflow hydra/launcher=vectorized
    mlflow ui --backend-store-uri sqlite:///outputs/mlflow.db --port 5055 &

run ``python scripts/mlflow_screenshot.py EXPERIMENT_ID docs/img/mlflow-sweep.png``.
"""

import sys

from playwright.sync_api import sync_playwright


def main(experiment_id: str, out: str, port: int = 5055) -> None:
    url = f"http://127.0.0.1:{port}/#/experiments/{experiment_id}/runs?compareRunsMode=CHART"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1500, "height": 950})
        page.goto(url)
        page.wait_for_timeout(6000)
        page.locator('[aria-label="Close"]').first.click(timeout=5000)  # the assistant panel
        page.get_by_text("Group by").first.click()
        page.get_by_text("rllab3.baseline").first.click()
        page.keyboard.press("Escape")
        page.wait_for_timeout(3000)
        page.screenshot(path=out)
        browser.close()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
