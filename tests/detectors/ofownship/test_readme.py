"""The README beside the package documents every `ownship` and `horizon` parameter
with its true default."""

import detectors.ofownship
from detectors.ofownship import OFOwnshipParams
from tests.detectors.readme_tables import readme_table_tests

(
    test_every_parameter_is_in_the_readme_with_its_default,
    test_field_names_are_unique_across_stages,
) = readme_table_tests(detectors.ofownship, OFOwnshipParams(), groups=("ownship", "horizon"))


def test_the_fallback_parameters_are_of_foe_dbscans():
    from detectors.ofdbscan import OFDBSCANParams

    assert OFOwnshipParams().ofdbscan == OFDBSCANParams()
