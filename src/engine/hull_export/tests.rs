use std::collections::HashMap;

use approx::assert_relative_eq;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

fn grid(dims: [usize; 3], voxel_cm: f64) -> Grid {
    Grid {
        origin_cm: [-3.0, 12.5, 40.0],
        voxel_cm,
        dims,
    }
}

fn set_where(g: &Grid, mut f: impl FnMut(DVec3) -> bool) -> VoxelSet {
    let mut set = VoxelSet::new(g.len());
    for v in 0..g.len() {
        if f(g.center_of_index(v)) {
            set.insert(v);
        }
    }
    set
}

/// Every undirected edge in exactly two triangles, and each direction exactly once (so the
/// two neighbours are wound consistently). Returns the number of edges.
fn assert_closed_and_oriented(mesh: &Mesh) -> usize {
    let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
    for &[a, b, c] in &mesh.triangles {
        assert!(
            a != b && b != c && c != a,
            "degenerate triangle {a} {b} {c}"
        );
        for e in [(a, b), (b, c), (c, a)] {
            *directed.entry(e).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &directed {
        assert_eq!(n, 1, "edge {a}->{b} used {n} times in one direction");
        assert_eq!(
            directed.get(&(b, a)),
            Some(&1),
            "edge {a}-{b} has no oppositely wound twin: the mesh is open or flipped"
        );
    }
    directed.len() / 2
}

#[test]
fn a_voxelised_sphere_gives_a_closed_outward_mesh_of_the_voxel_volume() {
    let g = grid([34, 30, 32], 0.5);
    let centre = DVec3::new(5.3, 20.1, 48.2);
    let radius_cm = 6.5;
    let set = set_where(&g, |p| p.distance(centre) < radius_cm);
    let mesh = surface_mesh(&g, &set);
    let edges = assert_closed_and_oriented(&mesh);
    // A closed surface of genus 0: V - E + F = 2.
    let euler = mesh.vertices_cm.len() as i64 - edges as i64 + mesh.triangles.len() as i64;
    assert_eq!(euler, 2);
    let voxel_volume = set.count() as f64 * g.voxel_cm.powi(3);
    let volume = mesh.enclosed_volume_cm3();
    assert!(volume > 0.0, "normals point inwards: volume {volume}");
    // The midpoint surface cuts the voxel staircase through the middle of its steps; what
    // is left is below a voxel layer's worth: 3 % at 13 voxels of radius.
    assert_relative_eq!(volume, voxel_volume, max_relative = 0.03);
    // Every vertex lies within half a voxel diagonal of the sphere.
    let slack = g.voxel_cm * 3f64.sqrt() / 2.0;
    for v in &mesh.vertices_cm {
        assert!((v.distance(centre) - radius_cm).abs() < slack);
    }
}

#[test]
fn any_occupancy_gives_a_closed_oriented_mesh() {
    // Random voxels are the hard case: diagonal neighbours on faces and across cells.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for trial in 0..6 {
        let g = grid([9, 7, 8], 1.0);
        let fill = 0.2 + 0.12 * f64::from(trial);
        let set = set_where(&g, |_| rng.random_bool(fill));
        let mesh = surface_mesh(&g, &set);
        assert_closed_and_oriented(&mesh);
        assert!(mesh.enclosed_volume_cm3() > 0.0);
    }
    // The whole grid is closed too: the surface wraps the grid's outer voxels.
    let g = grid([4, 5, 6], 1.0);
    let full = set_where(&g, |_| true);
    let mesh = surface_mesh(&g, &full);
    assert_closed_and_oriented(&mesh);
    assert!(surface_mesh(&g, &VoxelSet::new(g.len())).is_empty());
}

#[test]
fn one_voxel_is_an_octahedron_around_its_centre() {
    let g = grid([3, 3, 3], 2.0);
    let mut set = VoxelSet::new(g.len());
    set.insert(g.index(1, 1, 1));
    let mesh = surface_mesh(&g, &set);
    assert_eq!(mesh.vertices_cm.len(), 6);
    assert_eq!(mesh.triangles.len(), 8);
    assert_closed_and_oriented(&mesh);
    // Vertices one half-voxel from the centre: volume (4/3) (s/2)^3.
    assert_relative_eq!(mesh.enclosed_volume_cm3(), 4.0 / 3.0, epsilon = 1e-9);
}

/// A parsed PLY header: format, elements (name, count, property lines), body offset.
struct Header {
    format: String,
    elements: Vec<(String, usize, Vec<String>)>,
    body: usize,
}

fn parse_header(bytes: &[u8]) -> Header {
    let end = b"end_header\n";
    let body = bytes
        .windows(end.len())
        .position(|w| w == end)
        .expect("no end_header")
        + end.len();
    let text = std::str::from_utf8(&bytes[..body]).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("ply"));
    let mut format = String::new();
    let mut elements: Vec<(String, usize, Vec<String>)> = Vec::new();
    for line in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", f, "1.0"] => format = (*f).to_string(),
            ["element", name, n] => {
                elements.push(((*name).to_string(), n.parse().unwrap(), vec![]));
            }
            ["property", rest @ ..] => elements.last_mut().unwrap().2.push(rest.join(" ")),
            ["comment", ..] | ["end_header"] => {}
            other => panic!("unexpected header line {other:?}"),
        }
    }
    Header {
        format,
        elements,
        body,
    }
}

#[test]
fn point_ply_headers_match_their_bodies() {
    let g = grid([6, 5, 4], 1.0);
    let set = set_where(&g, |p| p.z < 42.0 && p.x > -2.0);
    let n = set.count();
    for format in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
        for colour in [PointColour::None, PointColour::Height] {
            let mut bytes = Vec::new();
            let written =
                write_points(&mut bytes, &g, &set, &PointsConfig { format, colour }).unwrap();
            assert_eq!(written, n);
            let h = parse_header(&bytes);
            assert_eq!(h.format, format.header_name());
            assert_eq!(h.elements.len(), 1);
            let (name, count, props) = &h.elements[0];
            assert_eq!((name.as_str(), *count), ("vertex", n));
            let coloured = colour == PointColour::Height;
            assert_eq!(props.len(), if coloured { 6 } else { 3 });
            assert_eq!(props[0], "float x");
            let body = &bytes[h.body..];
            match format {
                PlyFormat::Ascii => {
                    let rows: Vec<&str> = std::str::from_utf8(body).unwrap().lines().collect();
                    assert_eq!(rows.len(), n);
                    let first: Vec<f64> = rows[0].split(' ').map(|v| v.parse().unwrap()).collect();
                    assert_eq!(first.len(), props.len());
                    let c = g.center_of_index((0..g.len()).find(|&v| set.contains(v)).unwrap());
                    assert_relative_eq!(first[0], c.x, epsilon = 1e-5);
                    assert_relative_eq!(first[2], c.z, epsilon = 1e-5);
                }
                PlyFormat::BinaryLittleEndian => {
                    let stride = 12 + if coloured { 3 } else { 0 };
                    assert_eq!(body.len(), n * stride);
                }
            }
        }
    }
}

#[test]
fn mesh_ply_round_trips_through_a_file() {
    let g = grid([8, 8, 8], 1.0);
    let set = set_where(&g, |p| p.distance(DVec3::new(1.0, 16.5, 44.0)) < 3.0);
    let mesh = surface_mesh(&g, &set);
    let dir = std::env::temp_dir().join(format!("voxarm-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for format in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
        let path = dir.join(format!("mesh_{}.ply", format.header_name()));
        write_mesh_ply(&path, &mesh, format).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let h = parse_header(&bytes);
        assert_eq!(h.elements[0].1, mesh.vertices_cm.len());
        assert_eq!(h.elements[1].0, "face");
        assert_eq!(h.elements[1].1, mesh.triangles.len());
        assert_eq!(h.elements[1].2, ["list uchar int vertex_indices"]);
        let body = &bytes[h.body..];
        let (nv, nf) = (mesh.vertices_cm.len(), mesh.triangles.len());
        match format {
            PlyFormat::Ascii => {
                let rows: Vec<&str> = std::str::from_utf8(body).unwrap().lines().collect();
                assert_eq!(rows.len(), nv + nf);
                let [a, b, c] = mesh.triangles[0];
                assert_eq!(rows[nv], format!("3 {a} {b} {c}"));
            }
            PlyFormat::BinaryLittleEndian => {
                assert_eq!(body.len(), nv * 12 + nf * 13);
                let last = &body[body.len() - 4..];
                let index = i32::from_le_bytes([last[0], last[1], last[2], last[3]]);
                assert_eq!(index as u32, mesh.triangles[nf - 1][2]);
            }
        }
    }
    let points = dir.join("points.ply");
    assert_eq!(
        write_points_ply(&points, &g, &set, &PointsConfig::default()).unwrap(),
        set.count()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn skin_labelled_points_take_the_skin_colour_and_the_rest_grey() {
    let g = grid([6, 5, 4], 1.0);
    let set = set_where(&g, |p| p.z < 42.0);
    let skin = set_where(&g, |p| p.z < 42.0 && p.x > 0.0);
    let config = PointsConfig {
        format: PlyFormat::Ascii,
        colour: PointColour::Skin,
    };
    let mut bytes = Vec::new();
    let n = write_labelled_points(&mut bytes, &g, &set, Some(&skin), &config).unwrap();
    assert_eq!(n, set.count());
    let h = parse_header(&bytes);
    assert_eq!(h.elements[0].2.len(), 6);
    let rows: Vec<Vec<f64>> = std::str::from_utf8(&bytes[h.body..])
        .unwrap()
        .lines()
        .map(|r| r.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (mut skin_rows, mut grey_rows) = (0, 0);
    for row in &rows {
        let rgb = [row[3], row[4], row[5]].map(|c| c as u8);
        if row[0] > 0.0 {
            assert_eq!(rgb, SKIN_RGB, "{row:?}");
            skin_rows += 1;
        } else {
            assert_eq!(rgb, NOT_SKIN_RGB, "{row:?}");
            grey_rows += 1;
        }
    }
    assert_eq!(
        (skin_rows, skin_rows + grey_rows),
        (skin.count(), set.count())
    );
    // No label: every voxel is "not skin".
    let mut unlabelled = Vec::new();
    write_labelled_points(&mut unlabelled, &g, &set, None, &config).unwrap();
    let body = parse_header(&unlabelled).body;
    let text = std::str::from_utf8(&unlabelled[body..]).unwrap();
    let grey = format!(
        " {} {} {}",
        NOT_SKIN_RGB[0], NOT_SKIN_RGB[1], NOT_SKIN_RGB[2]
    );
    assert_eq!(
        text.lines().filter(|l| l.ends_with(&grey)).count(),
        set.count()
    );
}

#[test]
fn height_colours_run_from_blue_to_red() {
    assert_eq!(height_colour(0.0), [0, 0, 255]);
    assert_eq!(height_colour(0.5), [0, 255, 0]);
    assert_eq!(height_colour(1.0), [255, 0, 0]);
    assert_eq!(height_colour(2.0), [255, 0, 0]);
}
