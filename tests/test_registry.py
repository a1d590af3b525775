import doctest

import pytest

import maskgen.registry
from maskgen.registry import Registry


def test_registry_doctest():
    assert doctest.testmod(maskgen.registry).failed == 0


def test_a_name_registers_once_and_order_is_kept():
    from types import SimpleNamespace as E

    r = Registry("thing", KeyError)
    r.add(E(name="b")), r.add(E(name="a"))
    assert r.names() == ("b", "a") and r.get("a").name == "a"
    with pytest.raises(ValueError, match="thing 'a' is registered already"):
        r.add(E(name="a"))
    with pytest.raises(KeyError, match="must be one of b, a"):
        r.get("c")
