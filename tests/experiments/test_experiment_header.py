"""The benchmark header's report of huge pages: glibc's tunable found among others, or not."""

from pathlib import Path

from experiments import common


def test_huge_pages_are_on_only_with_the_tunable_and_the_kernel_s_huge_pages(monkeypatch):
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.mem.tagging=0:glibc.malloc.hugetlb=1")
    with_tunable = common.huge_pages()
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=10")
    other_value = common.huge_pages()
    monkeypatch.delenv("GLIBC_TUNABLES")
    unset = common.huge_pages()
    thp = Path("/sys/kernel/mm/transparent_hugepage/enabled")
    if not thp.exists() or "[never]" in thp.read_text():
        assert with_tunable.startswith("off (") and other_value == unset == with_tunable
    else:
        assert with_tunable == "on"
        assert (
            other_value
            == unset
            == "off (start the process with GLIBC_TUNABLES=glibc.malloc.hugetlb=1, as the Makefile does)"
        )
