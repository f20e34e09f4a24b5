"""scripts/trust_region_study.py: its table is written from the summaries it computes (a key
the table read under another name than summarise wrote it failed every finished study)."""


def test_the_table_reads_what_summarise_writes(load_script):
    study = load_script("trust_region_study")
    run = {
        "iterations": [
            {"reward": 0.6 + 0.01 * k, "distances_mm": [1.0, 2.0, 3.0]} for k in range(20)
        ]
    }
    report = {
        "methods": {"rwr": {"runs": [run, run], "summary": {"reward_rose_in_every_run": True}}}
    }
    summary = study.summarise(report)
    assert summary["best_reward_after_11_iterations"] == 0.6 + 0.11
    text = study.table([{"seed": 0, "rwr_max_step": 4.0, "summary": summary}])
    assert text.splitlines()[2] == "| 0 | 4.0 | 0.7900 +- 0.000 | 2.00 (2.00, 2.00) | 0 | 0.710 |"
