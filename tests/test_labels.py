from rastergen.labels import (
    COMPONENT,
    COMPONENT_CLASS,
    LABEL_SETS,
    PAPER_COMPONENT_OF,
    ComponentClass,
    paper_component_id,
)


def test_component_class_ids_match_the_enum():
    for cls in ComponentClass:
        assert COMPONENT_CLASS.labels[int(cls)].name in (cls.key, "not_a_component")


def test_every_class_maps_onto_the_paper_key():
    assert set(PAPER_COMPONENT_OF) == set(ComponentClass)
    names = {lab.name for lab in COMPONENT.labels}
    assert {"wall", "column", "beam", "window", "frame", "balcony"} <= names
    assert paper_component_id(ComponentClass.WINDOW_FRAME) == COMPONENT.by_name("frame").id
    assert paper_component_id(ComponentClass.NONE) == 0


def test_label_sets_serialise_with_distinct_colours():
    for s in LABEL_SETS.values():
        data = s.to_json()
        assert [x["id"] for x in data["labels"]] == list(range(len(s.labels)))
        assert len({tuple(x["color"]) for x in data["labels"]}) == len(s.labels)
