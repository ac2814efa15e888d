"""The project stands on its own: nothing in the repository reads or cites the workplace's material beside a
checkout (a user's clone has no such folder). The reference data it needs live in the repository with their
citations (studies/dam_break/reference, docs/yade_foamcoupling_*.md)."""
import re
import subprocess

from conftest import REPO

PATTERN = re.compile(r"(^|[^A-Za-z0-9_])shared/(reference|notes|hooks)|\"shared\"\s*/\s*\"reference\"")


def test_no_file_reads_material_outside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    offenders = []
    for name in files:
        path = REPO / name
        try:
            text = path.read_text(errors="ignore")
        except (IsADirectoryError, FileNotFoundError):
            continue
        offenders += [f"{name}:{k + 1}" for k, line in enumerate(text.splitlines()) if PATTERN.search(line)]
    assert not offenders, offenders


def test_the_dam_break_reference_is_in_the_repository():
    from sphdem.analysis import dam_break
    assert dam_break.reference_dir().resolve().is_relative_to(REPO.resolve())
    assert len(dam_break.load_reference()) > 5
