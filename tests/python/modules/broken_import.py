"""Test module that cannot be imported."""
import mrtb_no_such_module  # noqa: F401
