"""A read-only attribute that reads the attribute of the same name on another attribute of its owner."""

from __future__ import annotations

from typing import Any, Generic, TypeVar, overload

T = TypeVar("T")


class Forwarded(Generic[T]):
    """``owner.name`` is ``owner.<via>.name``: one declaration per forwarded attribute.

    Parameters
    ----------
    via : str
        The owner's attribute that holds the value (a field or a property).

    Examples
    --------
    >>> class Scenario:
    ...     substeps = Forwarded[int]("options")
    """

    def __init__(self, via: str) -> None:
        self.via = via
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> Forwarded[T]: ...

    @overload
    def __get__(self, obj: object, objtype: type | None = None) -> T: ...

    def __get__(self, obj: Any, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        return getattr(getattr(obj, self.via), self.name)
