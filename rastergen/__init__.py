"""rastergen: synthetic inspection testbeds of earthquake-damaged RC buildings.

The pipeline (see DESIGN.md) runs spec -> geometry -> structure -> damage ->
materials -> scene -> cameras -> render -> dataset; each stage is a subpackage.
"""

__version__ = "0.1.0"
