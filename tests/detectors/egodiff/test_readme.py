"""The README beside the package documents every parameter with its true default."""

import detectors.egodiff
from detectors.egodiff import EgoDiffParams
from tests.detectors.readme_tables import readme_table_tests, readme_text

(
    test_every_parameter_is_in_the_readme_with_its_default,
    test_field_names_are_unique_across_stages,
) = readme_table_tests(detectors.egodiff, EgoDiffParams())


def test_the_readme_cites_the_method():
    readme = readme_text(detectors.egodiff)
    assert "Fast and robust UAV to UAV detection and tracking" in readme
    assert "IROS 2016" in readme
