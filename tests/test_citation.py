"""CITATION.cff: valid Citation File Format 1.2.0 (cffconvert's schema check), the project's version and
license as pyproject says, and the reproduced paper cited by the title its text gives, with no
author or venue that the text does not give."""

from importlib import metadata
from pathlib import Path

import pytest
from cffconvert import Citation  # the dev extra

ROOT = Path(__file__).resolve().parents[1]
PAPER_TITLE = "Robust tracking control of wheeled mobile robot subject to uncertainties"


@pytest.fixture(scope="module")
def citation():
    return Citation((ROOT / "CITATION.cff").read_text())


def test_citation_file_is_valid_cff_1_2_0(citation):
    assert citation.cffobj["cff-version"] == "1.2.0"
    citation.validate()  # raises on any schema violation
    assert "wmr-gym" in citation.as_bibtex()
    assert "(version 0.2.0)" in citation.as_apalike()


def test_citation_names_the_project_as_pyproject_does(citation):
    project = metadata.metadata("wmr-gym")  # pyproject's [project], as installed
    assert citation.cffobj["version"] == project["Version"]
    assert citation.cffobj["license"] == project["License"] == "MIT"
    assert citation.cffobj["title"].startswith(project["Name"])


def test_the_paper_is_cited_by_its_title_without_invented_authors_or_venue(citation):
    (paper,) = [reference for reference in citation.cffobj["references"] if reference["title"] == PAPER_TITLE]
    assert paper["authors"] == [{"name": "anonymous"}]
    assert not {"journal", "conference", "collection-title", "publisher", "doi", "year", "volume"} & set(paper)
    assert "neither the authors nor the venue" in " ".join(paper["notes"].split())
