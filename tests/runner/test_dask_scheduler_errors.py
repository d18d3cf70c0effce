"""A Dask scheduler given by address must be usable: a clear error instead of a hang."""

from __future__ import annotations

import logging

import pytest

from uqmob import executors
from uqmob.errors import UserInputError
from uqmob.executors import make_executor


def test_a_scheduler_without_workers_is_an_error_not_a_hang(monkeypatch):
    from distributed import LocalCluster

    monkeypatch.setattr(executors, "WORKER_WAIT_S", 1.0)  # the default (30 s) is for real clusters
    with LocalCluster(n_workers=0, dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        address = cluster.scheduler_address
        with pytest.raises(UserInputError) as info:
            make_executor("dask", scheduler=address)
    assert str(info.value) == (
        f"--scheduler {address!r}: no workers connected to {address} within 1 s; "
        "start some with `dask worker ADDRESS`"
    )


def test_a_malformed_scheduler_address_names_it():
    with pytest.raises(
        UserInputError, match=r"--scheduler 'notanaddress': cannot connect: .*tcp://HOST:8786"
    ):
        make_executor("dask", scheduler="notanaddress")
