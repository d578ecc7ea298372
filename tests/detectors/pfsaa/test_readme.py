"""The README beside the package documents every parameter with its true default."""

import detectors.pfsaa
from detectors.pfsaa.detector import PfSaaParams
from tests.detectors.readme_tables import readme_table_tests

(
    test_every_parameter_is_in_the_readme_with_its_default,
    test_field_names_are_unique_across_stages,
) = readme_table_tests(detectors.pfsaa, PfSaaParams())
