"""Every committed scene and study table loads and validates (issue 12): a schema change that breaks a
scene someone would run from the repository fails here, not in a user's first run. Loading also expands
the mixer sections (no fill, no run). Study cases load with the study's reduced overrides and with none
(the paper size), as `sphdem study` would build them."""
import json

import pytest

from conftest import REPO
from sphdem import scene as scene_mod
from sphdem.study import read_cases

NOT_SCENES = {"studies/calibration/coupling.json"}  # the calibrated constants, read by sphdem.calibration
# Committed to show a refusal: the paper's Table 4 contact is over-damped (test_mixer_setup has the detail).
REFUSED = {"studies/mixer/scene_table4_contact.json": "over-damped"}
SCENES = sorted(p for p in [*REPO.glob("studies/**/*.json"), *REPO.glob("yade_scripts/*.json")]
                if p.name != "study.json" and "results" not in p.parts
                and str(p.relative_to(REPO)) not in NOT_SCENES)
STUDIES = sorted(REPO.glob("studies/*/study.json"))


def test_the_repository_has_scenes_and_studies():
    assert len(SCENES) >= 15 and len(STUDIES) >= 4


@pytest.mark.parametrize("path", SCENES, ids=[str(p.relative_to(REPO)) for p in SCENES])
def test_every_committed_scene_validates(path):
    refusal = REFUSED.get(str(path.relative_to(REPO)))
    if refusal:
        with pytest.raises(scene_mod.SceneError, match=refusal):
            scene_mod.load(path)
        return
    scene = scene_mod.load(path)
    assert scene["name"] and scene["time"]["end"] > 0


@pytest.mark.parametrize("study", STUDIES, ids=[p.parent.name for p in STUDIES])
def test_every_study_case_validates(study):
    spec = json.loads(study.read_text())
    cases = read_cases(study.parent / "cases.csv")
    assert cases, study
    for size, scene_key, base in (("reduced", "scene", spec.get("reduced", {})), ("paper", "paper_scene", {})):
        if scene_key not in spec:
            continue
        for case in cases:
            scene = scene_mod.load(study.parent / spec[scene_key], {**base, **case["sets"]})
            for key, value in case["sets"].items():  # the case's own values reach the scene
                if not key.startswith("mixer."):
                    node = scene
                    for part in key.split("."):
                        node = node[part]
                    assert node == value, (size, case["case"], key)
