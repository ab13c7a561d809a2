"""The pages say what the results say: every generated table is current, and the README stays short."""

from lab.docs import ROOT, pages, render
from lab.shelve import recorded_mean, runs_behind_numbers
from evolve import shelf


def test_every_generated_table_is_what_make_docs_writes():
    stale = [page.name for page in pages() if render(page.read_text()) != page.read_text()]
    assert not stale, f"run `make docs`: {stale}"


def test_the_readme_is_short_and_results_open_with_the_summary():
    assert len((ROOT / "README.md").read_text()) < 10_000
    head = (ROOT / "docs" / "results.md").read_text().splitlines()[:40]
    assert "<!-- table: summary -->" in head


def test_every_shelf_policy_behind_a_number_scores_what_its_results_file_records():
    on_shelf = shelf.files()
    for _, name, results, variant in runs_behind_numbers(ROOT / "runs"):
        if name in on_shelf:
            policy = shelf.read(on_shelf[name])
            assert policy.provenance["results"] == results
            assert policy.evaluation["policy"]["mean"] == recorded_mean(ROOT / results, variant, policy.config.seed), name


def test_the_python_example_of_a_users_own_goal_runs_and_gets_near_the_goal(tmp_path, monkeypatch, capsys):
    text = (ROOT / "docs" / "policy.md").read_text()
    block = text.split("<!-- example: own-goal -->\n```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "docs/policy.md", "exec"), {})
    assert float(capsys.readouterr().out) < 0.35
