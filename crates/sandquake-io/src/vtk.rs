//! ParaView files of a run: each snapshot of an output file as three VTK unstructured grids
//! (XML, ASCII, numbers written to round-trip exactly) and a PVD collection of each with the
//! snapshots' times, so ParaView opens the run as time series.
//!
//! - `particles_NNNNNN.vtu`: a vertex per particle at its centre, with `radius` (m), `velocity`
//!   (m/s, 3 components, z = 0), `angular_velocity` (rad/s), `role` (0 grain, 1 wall particle,
//!   laminar or rigid, 2 bottom row) and `id` (its index in the output file);
//! - `contacts_NNNNNN.vtu`: a line per force-carrying contact between the two centres, with
//!   `normal_force` and `tangential_force` (N) and `normal` (the unit vector from i to j);
//! - `pores_NNNNNN.vtu` (saturated runs): a polygon per pore through its corner particles'
//!   centres, with `pressure` (excess, N/m), `water` and `area` (m^2).
//!
//! - `cell_NNNNNN.vtu` (element tests): the periodic cell as a polygon. Their particle files
//!   carry the images of the grains that reach across a face as points of their own (`image`
//!   1, `id` the grain's), and a contact to an image of j is drawn to that image.
//!
//! The points of every file are the particle centres, so the three overlay exactly.

use ndarray::Array2;
use sandquake::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A snapshot's pores: pressure, water, area, polygon vertices, polygon offsets.
type PoreArrays = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<u32>, Vec<u32>);

/// One snapshot as read from the output file.
struct Snapshot {
    time: f64,
    position: Array2<f64>,
    velocity: Array2<f64>,
    angular_velocity: Vec<f64>,
    radius: Vec<f64>,
    role: Vec<u8>,
    contact_i: Vec<u32>,
    contact_j: Vec<u32>,
    normal_force: Vec<f64>,
    tangential_force: Vec<f64>,
    pores: Option<PoreArrays>,
    /// An element test's cell (edges as columns) and each contact's image of j.
    cell: Option<Array2<f64>>,
    contact_image: Option<Array2<i32>>,
    /// Each point's particle in the file, and whether the point is a periodic image.
    id: Vec<usize>,
    image: Vec<u8>,
}

impl Snapshot {
    /// An element test's snapshot with the images of the grains that reach across a face of
    /// the cell (each drawn a second time, `image` 1, beside the cell's opposite face) and
    /// every contact drawn to the image of j it touches.
    fn with_images(mut self) -> Self {
        let (Some(h), Some(images)) = (self.cell.clone(), self.contact_image.clone()) else { return self };
        let n = self.radius.len();
        let (h11, h12, h22) = (h[[0, 0]], h[[0, 1]], h[[1, 1]]);
        let reduced = |x: f64, y: f64| ((x - h12 * y / h22) / h11, y / h22);
        let mut points: Vec<(usize, [i32; 2])> = (0..n).map(|i| (i, [0, 0])).collect();
        let mut index = std::collections::HashMap::new();
        for i in 0..n {
            let (sx, sy) = reduced(self.position[[i, 0]], self.position[[i, 1]]);
            let (rx, ry) = (self.radius[i] / h11, self.radius[i] / h22);
            for a in -1..=1 {
                for b in -1..=1 {
                    let (x, y) = (sx + a as f64, sy + b as f64);
                    if (a, b) != (0, 0) && x > -rx && x < 1.0 + rx && y > -ry && y < 1.0 + ry {
                        index.insert((i, [a, b]), points.len());
                        points.push((i, [a, b]));
                    }
                }
            }
        }
        for k in 0..self.contact_j.len() {
            let m = [images[[k, 0]], images[[k, 1]]];
            if m != [0, 0] {
                let j = self.contact_j[k] as usize;
                let at = *index.entry((j, m)).or_insert_with(|| {
                    points.push((j, m));
                    points.len() - 1
                });
                self.contact_j[k] = at as u32;
            }
        }
        let shift = |m: [i32; 2]| [m[0] as f64 * h11 + m[1] as f64 * h12, m[1] as f64 * h22];
        let mut position = Array2::zeros((points.len(), 2));
        let mut velocity = Array2::zeros((points.len(), 2));
        for (p, &(i, m)) in points.iter().enumerate() {
            let d = shift(m);
            position[[p, 0]] = self.position[[i, 0]] + d[0];
            position[[p, 1]] = self.position[[i, 1]] + d[1];
            velocity[[p, 0]] = self.velocity[[i, 0]];
            velocity[[p, 1]] = self.velocity[[i, 1]];
        }
        self.angular_velocity = points.iter().map(|&(i, _)| self.angular_velocity[i]).collect();
        self.radius = points.iter().map(|&(i, _)| self.radius[i]).collect();
        self.role = points.iter().map(|&(i, _)| self.role[i]).collect();
        self.image = points.iter().map(|&(_, m)| u8::from(m != [0, 0])).collect();
        self.id = points.iter().map(|&(i, _)| i).collect();
        self.position = position;
        self.velocity = velocity;
        self
    }

    /// The cell as a snapshot of its four corners (for one polygon).
    fn cell_outline(&self) -> Option<Snapshot> {
        let h = self.cell.as_ref()?;
        let corners = [[0.0, 0.0], [h[[0, 0]], h[[1, 0]]], [h[[0, 0]] + h[[0, 1]], h[[1, 0]] + h[[1, 1]]], [h[[0, 1]], h[[1, 1]]]];
        Some(Snapshot {
            time: self.time,
            position: Array2::from_shape_vec((4, 2), corners.iter().flatten().copied().collect()).expect("4 x 2"),
            velocity: Array2::zeros((4, 2)),
            angular_velocity: vec![0.0; 4],
            radius: vec![0.0; 4],
            role: vec![0; 4],
            contact_i: Vec::new(),
            contact_j: Vec::new(),
            normal_force: Vec::new(),
            tangential_force: Vec::new(),
            pores: None,
            cell: None,
            contact_image: None,
            id: (0..4).collect(),
            image: vec![0; 4],
        })
    }
}

fn read_snapshot(g: &hdf5::Group) -> hdf5::Result<Snapshot> {
    let pores = if g.link_exists("pore_area") {
        Some((
            g.dataset("pore_pressure")?.read_raw()?,
            g.dataset("pore_water")?.read_raw()?,
            g.dataset("pore_area")?.read_raw()?,
            g.dataset("pore_polygon_vertices")?.read_raw()?,
            g.dataset("pore_polygon_offsets")?.read_raw()?,
        ))
    } else {
        None
    };
    Ok(Snapshot {
        time: g.attr("time")?.read_scalar()?,
        position: g.dataset("position")?.read_2d()?,
        velocity: g.dataset("velocity")?.read_2d()?,
        angular_velocity: g.dataset("angular_velocity")?.read_raw()?,
        radius: g.dataset("radius")?.read_raw()?,
        // `role`; files written before it was named so call it `kind`
        role: g.dataset("role").or_else(|_| g.dataset("kind"))?.read_raw()?,
        contact_i: g.dataset("contact_i")?.read_raw()?,
        contact_j: g.dataset("contact_j")?.read_raw()?,
        normal_force: g.dataset("normal_force")?.read_raw()?,
        tangential_force: g.dataset("tangential_force")?.read_raw()?,
        pores,
        cell: if g.link_exists("cell") { Some(g.dataset("cell")?.read_2d()?) } else { None },
        contact_image: if g.link_exists("contact_image") { Some(g.dataset("contact_image")?.read_2d()?) } else { None },
        id: Vec::new(),
        image: Vec::new(),
    })
    .map(|mut s: Snapshot| {
        s.id = (0..s.radius.len()).collect();
        s.image = vec![0; s.radius.len()];
        s.with_images()
    })
}

/// A DataArray of numbers, `components` per tuple.
fn data_array<T: std::fmt::Display>(o: &mut String, ty: &str, name: &str, components: usize, values: impl Iterator<Item = T>) {
    if components == 1 {
        let _ = write!(o, "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">");
    } else {
        let _ = write!(o, "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"ascii\">");
    }
    for (k, v) in values.enumerate() {
        if k > 0 {
            o.push(' ');
        }
        let _ = write!(o, "{v}");
    }
    o.push_str("</DataArray>\n");
}

/// f64 written to round-trip (Rust's shortest exact form).
struct Exact(f64);
impl std::fmt::Display for Exact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:e}", self.0)
    }
}

/// A VTU of the particle centres as points and `cells` (connectivity per cell, VTK type),
/// with point data and cell data written by the closures.
fn unstructured(s: &Snapshot, cells: &[(Vec<u32>, u8)], point_data: impl FnOnce(&mut String), cell_data: impl FnOnce(&mut String)) -> String {
    let n = s.radius.len();
    let mut o = String::new();
    o.push_str(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n",
    );
    let _ = writeln!(
        o,
        "<FieldData><DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{}</DataArray></FieldData>",
        Exact(s.time)
    );
    let _ = writeln!(o, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{}\">", cells.len());
    o.push_str("<PointData>\n");
    point_data(&mut o);
    o.push_str("</PointData>\n<CellData>\n");
    cell_data(&mut o);
    o.push_str("</CellData>\n<Points>\n");
    data_array(&mut o, "Float64", "Points", 3, (0..n).flat_map(|i| [Exact(s.position[[i, 0]]), Exact(s.position[[i, 1]]), Exact(0.0)]));
    o.push_str("</Points>\n<Cells>\n");
    data_array(&mut o, "Int64", "connectivity", 1, cells.iter().flat_map(|(c, _)| c.iter().copied()));
    let mut end = 0usize;
    data_array(
        &mut o,
        "Int64",
        "offsets",
        1,
        cells.iter().map(|(c, _)| {
            end += c.len();
            end
        }),
    );
    data_array(&mut o, "UInt8", "types", 1, cells.iter().map(|(_, t)| *t));
    o.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    o
}

const VTK_VERTEX: u8 = 1;
const VTK_LINE: u8 = 3;
const VTK_POLYGON: u8 = 7;

/// Writes the snapshots of `h5` into `dir` (created if missing): the VTU files and
/// `particles.pvd`, `contacts.pvd` and (saturated) `pores.pvd`. Returns the PVD paths.
pub fn export(h5: &Path, dir: &Path) -> sandquake::Result<Vec<PathBuf>> {
    let io = |path: &Path, e: String| Error::Input { path: path.display().to_string(), message: e };
    let out = |path: &Path, e: String| Error::Output { path: path.display().to_string(), message: e };
    let f = hdf5::File::open(h5).map_err(|e| io(h5, format!("cannot open the output file: {e}")))?;
    let snaps = f.group("snapshots").map_err(|e| io(h5, format!("no snapshots: {e}")))?;
    let mut names = snaps.member_names().map_err(|e| io(h5, e.to_string()))?;
    names.sort();
    if names.is_empty() {
        return Err(io(h5, "the file has no snapshots to export".into()));
    }
    std::fs::create_dir_all(dir).map_err(|e| out(dir, format!("cannot create the VTK directory: {e}")))?;
    let mut collections: Vec<(&str, Vec<(f64, String)>)> =
        vec![("particles", Vec::new()), ("contacts", Vec::new()), ("pores", Vec::new()), ("cell", Vec::new())];
    for name in &names {
        let g = snaps.group(name).map_err(|e| io(h5, e.to_string()))?;
        let s = read_snapshot(&g).map_err(|e| io(h5, format!("snapshot {name}: {e}")))?;
        let n = s.radius.len();
        let particles = unstructured(
            &s,
            &(0..n as u32).map(|i| (vec![i], VTK_VERTEX)).collect::<Vec<_>>(),
            |o| {
                data_array(o, "Float64", "radius", 1, s.radius.iter().map(|&v| Exact(v)));
                data_array(o, "Float64", "velocity", 3, (0..n).flat_map(|i| [Exact(s.velocity[[i, 0]]), Exact(s.velocity[[i, 1]]), Exact(0.0)]));
                data_array(o, "Float64", "angular_velocity", 1, s.angular_velocity.iter().map(|&v| Exact(v)));
                data_array(o, "UInt8", "role", 1, s.role.iter());
                data_array(o, "Int64", "id", 1, s.id.iter());
                if s.cell.is_some() {
                    data_array(o, "UInt8", "image", 1, s.image.iter());
                }
            },
            |_| {},
        );
        let contacts = unstructured(
            &s,
            &s.contact_i.iter().zip(&s.contact_j).map(|(&i, &j)| (vec![i, j], VTK_LINE)).collect::<Vec<_>>(),
            |_| {},
            |o| {
                data_array(o, "Float64", "normal_force", 1, s.normal_force.iter().map(|&v| Exact(v)));
                data_array(o, "Float64", "tangential_force", 1, s.tangential_force.iter().map(|&v| Exact(v)));
                let unit = |i: u32, j: u32| {
                    let (dx, dz) = (s.position[[j as usize, 0]] - s.position[[i as usize, 0]], s.position[[j as usize, 1]] - s.position[[i as usize, 1]]);
                    let d = (dx * dx + dz * dz).sqrt();
                    [Exact(dx / d), Exact(dz / d), Exact(0.0)]
                };
                data_array(o, "Float64", "normal", 3, s.contact_i.iter().zip(&s.contact_j).flat_map(|(&i, &j)| unit(i, j)));
            },
        );
        let mut files = vec![("particles", particles), ("contacts", contacts)];
        if let Some(outline) = s.cell_outline() {
            files.push(("cell", unstructured(&outline, &[(vec![0, 1, 2, 3], VTK_POLYGON)], |_| {}, |_| {})));
        }
        if let Some((pressure, water, area, vertices, offsets)) = &s.pores {
            let polygons: Vec<(Vec<u32>, u8)> = offsets.windows(2).map(|w| (vertices[w[0] as usize..w[1] as usize].to_vec(), VTK_POLYGON)).collect();
            files.push((
                "pores",
                unstructured(
                    &s,
                    &polygons,
                    |_| {},
                    |o| {
                        data_array(o, "Float64", "pressure", 1, pressure.iter().map(|&v| Exact(v)));
                        data_array(o, "Float64", "water", 1, water.iter().map(|&v| Exact(v)));
                        data_array(o, "Float64", "area", 1, area.iter().map(|&v| Exact(v)));
                    },
                ),
            ));
        }
        for (kind, text) in files {
            let file = format!("{kind}_{name}.vtu");
            std::fs::write(dir.join(&file), text).map_err(|e| out(&dir.join(&file), format!("cannot write: {e}")))?;
            collections.iter_mut().find(|c| c.0 == kind).expect("a known kind").1.push((s.time, file));
        }
    }
    let mut written = Vec::new();
    for (kind, entries) in collections {
        if entries.is_empty() {
            continue;
        }
        let mut o = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
        for (t, file) in entries {
            let _ = writeln!(o, "<DataSet timestep=\"{}\" part=\"0\" file=\"{file}\"/>", Exact(t));
        }
        o.push_str("</Collection>\n</VTKFile>\n");
        let path = dir.join(format!("{kind}.pvd"));
        std::fs::write(&path, o).map_err(|e| out(&path, format!("cannot write: {e}")))?;
        written.push(path);
    }
    Ok(written)
}
