// Depth prepass of the hair material: the same ribbons, depth only, so that the main pass shades each pixel's
// front-most hair once instead of every overlapping fibre.

#import hair::ribbon::{Vertex, RibbonOut, ribbon_vertex}

@vertex
fn vertex(v: Vertex) -> RibbonOut {
    return ribbon_vertex(v);
}
