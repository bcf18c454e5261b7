"""The README's first screen: the scenario it shows is the repository's rod file."""

from conftest import ROOT, SCENES


def test_the_readme_shows_config_scenes_rod_yaml_as_it_is():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    shown = text.split("```yaml\n", 1)[1].split("```", 1)[0]
    assert shown == (SCENES / "rod.yaml").read_text(encoding="utf-8")
