"""Fixture scopes the tests share."""

from __future__ import annotations

import os


def module_scope_unless_mutating(fixture_name, config):
    """Module scope, except under mutmut (which sets MUTANT_UNDER_TEST): mutmut ties a
    test to the code it ran, and a module fixture runs the code only in the first
    test that asks for it, so the others would never be run against a mutant."""
    return "function" if "MUTANT_UNDER_TEST" in os.environ else "module"
